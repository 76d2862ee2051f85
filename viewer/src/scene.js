// The static and per-frame parts of the 3-D scene, each one draw call whatever the swarm size:
// quadcopters and safety zones as instanced meshes, links, trails and plans as one line buffer
// each. The world is z-up and in metres, as the run's files.
import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';

//! A distinct colour per quadcopter: a fixed palette for small swarms, golden-ratio hues beyond.
export function agentColour(i, n) {
  const palette = [0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x17becf, 0xbcbd22, 0x7f7f7f];
  if (n <= palette.length) return new THREE.Color(palette[i]);
  return new THREE.Color().setHSL((i * 0.6180339887) % 1, 0.65, 0.48);
}

function paint(geometry, colour) {
  const c = new THREE.Color(colour);
  const count = geometry.attributes.position.count;
  const rgb = new Float32Array(count * 3);
  for (let k = 0; k < count; ++k) rgb.set([c.r, c.g, c.b], 3 * k);
  geometry.setAttribute('color', new THREE.BufferAttribute(rgb, 3));
  return geometry.index ? geometry.toNonIndexed() : geometry;
}

//! The quadcopter model, `span` metres from rotor tip to rotor tip, x forward, z up: a body, two
//! crossed arms, four rotor discs (the two front ones light), as one geometry with vertex colours
//! (multiplied by each instance's colour).
export function quadcopterGeometry(span) {
  const arm = span / 2 - span * 0.14;   // centre to rotor axis
  const rotor = span * 0.14;           // rotor radius
  const parts = [];
  const body = new THREE.BoxGeometry(span * 0.22, span * 0.16, span * 0.08);
  parts.push(paint(body, 0xffffff));
  for (const angle of [Math.PI / 4, -Math.PI / 4]) {
    const a = new THREE.BoxGeometry(2 * arm, span * 0.035, span * 0.03);
    a.rotateZ(angle);
    parts.push(paint(a, 0x555555));
  }
  for (let k = 0; k < 4; ++k) {
    const angle = Math.PI / 4 + (k * Math.PI) / 2;  // front-left, back-left, back-right, front-right
    const disc = new THREE.CircleGeometry(rotor, 10);
    disc.translate(arm * Math.cos(angle), arm * Math.sin(angle), span * 0.03);
    const front = Math.cos(angle) > 0;
    parts.push(paint(disc, front ? 0xeeeeee : 0x333333));
  }
  const g = mergeGeometries(parts.map((p) => { p.deleteAttribute('uv'); return p; }));
  g.computeBoundingSphere();
  return g;
}

//! n instances of `geometry` with per-instance colours; matrices are written every frame.
export function instanced(geometry, material, n) {
  const mesh = new THREE.InstancedMesh(geometry, material, n);
  mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
  mesh.frustumCulled = false;  // the instances move: no bounding sphere to trust
  for (let i = 0; i < n; ++i) mesh.setColorAt(i, new THREE.Color(1, 1, 1));
  return mesh;
}

//! A LineSegments of up to `segments` segments with vertex colours, for buffers rewritten in place.
export function lineBuffer(segments, opacity = 1) {
  const g = new THREE.BufferGeometry();
  const pos = new THREE.BufferAttribute(new Float32Array(segments * 6), 3);
  const col = new THREE.BufferAttribute(new Float32Array(segments * 6), 3);
  pos.setUsage(THREE.DynamicDrawUsage);
  col.setUsage(THREE.DynamicDrawUsage);
  g.setAttribute('position', pos);
  g.setAttribute('color', col);
  g.setDrawRange(0, 0);
  const m = new THREE.LineBasicMaterial({ vertexColors: true, transparent: opacity < 1, opacity, depthWrite: opacity >= 1 });
  const lines = new THREE.LineSegments(g, m);
  lines.frustumCulled = false;
  return lines;
}

//! Obstacles (solid) and their keep-out zones (obstacle grown by D: translucent), z from 0 to top.
export function obstacles(list, D, top) {
  const group = new THREE.Group();
  const solid = new THREE.MeshLambertMaterial({ color: 0x8a8f98 });
  const zone = new THREE.MeshBasicMaterial({ color: 0xd04040, transparent: true, opacity: 0.12, depthWrite: false });
  const edge = new THREE.LineBasicMaterial({ color: 0xd04040, transparent: true, opacity: 0.5 });
  const add = (geometry, material, at) => {
    const m = new THREE.Mesh(geometry, material);
    m.position.copy(at);
    group.add(m);
    return m;
  };
  for (const o of list) {
    if (o.type === 'cylinder') {
      const h = Math.max(top, 0.5);
      const at = new THREE.Vector3(o.center[0], o.center[1], h / 2);
      add(new THREE.CylinderGeometry(o.radius, o.radius, h, 24).rotateX(Math.PI / 2), solid, at);
      add(new THREE.CylinderGeometry(o.radius + D, o.radius + D, h, 32, 1, true).rotateX(Math.PI / 2), zone, at);
      const ring = new THREE.EdgesGeometry(new THREE.CylinderGeometry(o.radius + D, o.radius + D, h, 32, 1, true).rotateX(Math.PI / 2));
      const l = new THREE.LineSegments(ring, edge);
      l.position.copy(at);
      group.add(l);
    } else if (o.type === 'sphere') {
      const at = new THREE.Vector3(...o.center);
      add(new THREE.SphereGeometry(Math.max(o.radius, 0.02), 24, 16), solid, at);
      add(new THREE.SphereGeometry(o.radius + D, 24, 16), zone, at);
    } else if (o.type === 'box') {
      const lo = new THREE.Vector3(...o.min), hi = new THREE.Vector3(...o.max);
      const size = hi.clone().sub(lo), at = lo.clone().add(hi).multiplyScalar(0.5);
      add(new THREE.BoxGeometry(size.x, size.y, size.z), solid, at);
      const grown = new THREE.BoxGeometry(size.x + 2 * D, size.y + 2 * D, size.z + 2 * D);
      add(grown, zone, at);
      const l = new THREE.LineSegments(new THREE.EdgesGeometry(grown), edge);
      l.position.copy(at);
      group.add(l);
    }
  }
  return group;
}

//! The workspace box's edges.
export function workspaceBox(ws) {
  const lo = new THREE.Vector3(...ws.min), hi = new THREE.Vector3(...ws.max);
  const size = hi.clone().sub(lo);
  const l = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(size.x, size.y, size.z)),
                                   new THREE.LineDashedMaterial({ color: 0x3060c0, dashSize: 0.2, gapSize: 0.1 }));
  l.position.copy(lo.clone().add(hi).multiplyScalar(0.5));
  l.computeLineDistances();
  return l;
}

function textSprite(text, height, colour = '#333') {
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const px = 48;
  ctx.font = `${px}px sans-serif`;
  canvas.width = Math.ceil(ctx.measureText(text).width) + 8;
  canvas.height = px + 12;
  ctx.font = `${px}px sans-serif`;
  ctx.fillStyle = colour;
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 4, canvas.height / 2);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthWrite: false, transparent: true }));
  s.scale.set((height * canvas.width) / canvas.height, height, 1);
  return s;
}

//! The ground grid (z = 0) over [lo, hi] in x-y, with metre labels along x and y and the axes.
export function ground(lo, hi) {
  const group = new THREE.Group();
  const extent = Math.max(hi.x - lo.x, hi.y - lo.y, 2);
  const cell = extent > 60 ? 10 : extent > 24 ? 5 : extent > 8 ? 2 : 1;  // [m]
  const x0 = Math.floor(lo.x / cell) * cell, x1 = Math.ceil(hi.x / cell) * cell;
  const y0 = Math.floor(lo.y / cell) * cell, y1 = Math.ceil(hi.y / cell) * cell;
  const v = [];
  for (let x = x0; x <= x1 + 1e-9; x += cell) v.push(x, y0, 0, x, y1, 0);
  for (let y = y0; y <= y1 + 1e-9; y += cell) v.push(x0, y, 0, x1, y, 0);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
  group.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xc8ccd2 })));
  const axes = new THREE.AxesHelper(cell);
  axes.position.z = 0.002;
  group.add(axes);
  const h = cell * 0.22;
  for (let x = x0; x <= x1 + 1e-9; x += cell) {
    const s = textSprite(`${+x.toFixed(2)}`, h, '#667');
    s.position.set(x, y0 - h, 0);
    group.add(s);
  }
  for (let y = y0; y <= y1 + 1e-9; y += cell) {
    const s = textSprite(`${+y.toFixed(2)}`, h, '#667');
    s.position.set(x0 - 1.6 * h, y, 0);
    group.add(s);
  }
  for (const [name, at, colour] of [['x', [cell * 1.15, 0, 0], '#c33'], ['y', [0, cell * 1.15, 0], '#393'], ['z', [0, 0, cell * 1.15], '#33c']]) {
    const s = textSprite(name, h * 1.3, colour);
    s.position.set(...at);
    group.add(s);
  }
  group.userData.cell = cell;
  return group;
}
