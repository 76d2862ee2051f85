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
  return geometry;
}

//! The quadcopter model, `span` metres from rotor tip to rotor tip, x forward, z up: a body, two
//! crossed arms, four rotor discs (the two front ones light), as one geometry with vertex colours
//! (multiplied by each instance's colour).
//! `low`: the same shape flat, with square rotors: 14 triangles instead of 76, for big
//! swarms: software WebGL's cost grows with the vertices drawn, and a quadcopter of a
//! 1000-swarm is a few pixels wide.
export function quadcopterGeometry(span, low = false) {
  const arm = span / 2 - span * 0.14;   // centre to rotor axis
  const rotor = span * 0.14;           // rotor radius
  const parts = [];
  if (low) {
    parts.push(paint(new THREE.PlaneGeometry(span * 0.22, span * 0.16).translate(0, 0, span * 0.035), 0xffffff));
    for (const angle of [Math.PI / 4, -Math.PI / 4]) parts.push(paint(new THREE.PlaneGeometry(2 * arm, span * 0.05).rotateZ(angle), 0x555555));
    for (let k = 0; k < 4; ++k) {
      const angle = Math.PI / 4 + (k * Math.PI) / 2;
      const disc = new THREE.PlaneGeometry(1.6 * rotor, 1.6 * rotor).rotateZ(Math.PI / 4).translate(arm * Math.cos(angle), arm * Math.sin(angle), span * 0.03);
      parts.push(paint(disc, Math.cos(angle) > 0 ? 0xeeeeee : 0x333333));
    }
    const g = mergeGeometries(parts.map((p) => { p.deleteAttribute('uv'); return p; }));
    g.computeBoundingSphere();
    return g;
  }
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

//! n copies of one small geometry in a single mesh (one draw call), each copy placed by a
//! position and a rotation written every frame. The copies are transformed here on the CPU
//! rather than by InstancedMesh: with software WebGL (SwiftShader) an instanced draw costs about
//! as much per instance as a small draw call (measured: 1000 instanced low-poly quadcopters drew
//! at half the frame rate of the same triangles in one buffer), while transforming 1000 x 44
//! vertices in JavaScript takes well under a millisecond.
export class SwarmMesh {
  constructor(geometry, material, n) {
    const g = geometry.index ? geometry : geometry.setIndex([...Array(geometry.attributes.position.count).keys()]);
    this.n = n;
    this.V = g.attributes.position.count;
    this.basePos = g.attributes.position.array;
    this.baseNormal = g.attributes.normal ? g.attributes.normal.array : null;
    this.baseColour = g.attributes.color ? g.attributes.color.array : null;
    const index = g.index.array, I = index.length;
    const big = new THREE.BufferGeometry();
    const idx = new (n * this.V > 65535 ? Uint32Array : Uint16Array)(n * I);
    for (let i = 0; i < n; ++i) for (let k = 0; k < I; ++k) idx[i * I + k] = index[k] + i * this.V;
    big.setIndex(new THREE.BufferAttribute(idx, 1));
    this.pos = new THREE.BufferAttribute(new Float32Array(n * this.V * 3), 3).setUsage(THREE.DynamicDrawUsage);
    big.setAttribute('position', this.pos);
    if (this.baseNormal) {
      this.normal = new THREE.BufferAttribute(new Float32Array(n * this.V * 3), 3).setUsage(THREE.DynamicDrawUsage);
      big.setAttribute('normal', this.normal);
    }
    this.colour = new THREE.BufferAttribute(new Float32Array(n * this.V * 3).fill(1), 3).setUsage(THREE.DynamicDrawUsage);
    big.setAttribute('color', this.colour);
    this.mesh = new THREE.Mesh(big, material);
    this.mesh.frustumCulled = false;  // the copies move: no bounding sphere to trust
  }
  //! Copy i's colour: the geometry's vertex colours times `c`.
  setColour(i, c) {
    const a = this.colour.array, b = this.baseColour;
    for (let v = 0; v < this.V; ++v) {
      const o = (i * this.V + v) * 3;
      a[o] = (b ? b[3 * v] : 1) * c.r;
      a[o + 1] = (b ? b[3 * v + 1] : 1) * c.g;
      a[o + 2] = (b ? b[3 * v + 2] : 1) * c.b;
    }
    this.colour.needsUpdate = true;
  }
  //! Places copy i at (x, y, z) rotated by the unit quaternion q (null: not rotated).
  place(i, x, y, z, q) {
    const P = this.pos.array, B = this.basePos, V = this.V;
    if (!q) {
      for (let v = 0; v < V; ++v) {
        const o = (i * V + v) * 3;
        P[o] = B[3 * v] + x; P[o + 1] = B[3 * v + 1] + y; P[o + 2] = B[3 * v + 2] + z;
      }
      if (this.normal) this.normal.array.set(this.baseNormal, i * V * 3);
      return;
    }
    // The rotation matrix of q, applied to every vertex and normal.
    const { x: qx, y: qy, z: qz, w: qw } = q;
    const xx = qx * qx, yy = qy * qy, zz = qz * qz, xy = qx * qy, xz = qx * qz, yz = qy * qz, wx = qw * qx, wy = qw * qy, wz = qw * qz;
    const m00 = 1 - 2 * (yy + zz), m01 = 2 * (xy - wz), m02 = 2 * (xz + wy);
    const m10 = 2 * (xy + wz), m11 = 1 - 2 * (xx + zz), m12 = 2 * (yz - wx);
    const m20 = 2 * (xz - wy), m21 = 2 * (yz + wx), m22 = 1 - 2 * (xx + yy);
    const N = this.normal ? this.normal.array : null, BN = this.baseNormal;
    for (let v = 0; v < V; ++v) {
      const o = (i * V + v) * 3, bx = B[3 * v], by = B[3 * v + 1], bz = B[3 * v + 2];
      P[o] = m00 * bx + m01 * by + m02 * bz + x;
      P[o + 1] = m10 * bx + m11 * by + m12 * bz + y;
      P[o + 2] = m20 * bx + m21 * by + m22 * bz + z;
      if (N) {
        const nx = BN[3 * v], ny = BN[3 * v + 1], nz = BN[3 * v + 2];
        N[o] = m00 * nx + m01 * ny + m02 * nz;
        N[o + 1] = m10 * nx + m11 * ny + m12 * nz;
        N[o + 2] = m20 * nx + m21 * ny + m22 * nz;
      }
    }
  }
  //! After the frame's place() calls.
  commit() {
    this.pos.needsUpdate = true;
    if (this.normal) this.normal.needsUpdate = true;
  }
}

//! Safety zones of a big swarm as round sprites of world diameter `diameter` facing the camera:
//! one point each instead of a polygon each (the same interface as SwarmMesh). `fov` [deg] of
//! the perspective camera, which PointsMaterial's size attenuation leaves out.
export class ZonePoints {
  constructor(n, diameter, fov, opacity) {
    this.pos = new THREE.BufferAttribute(new Float32Array(n * 3), 3).setUsage(THREE.DynamicDrawUsage);
    this.colour = new THREE.BufferAttribute(new Float32Array(n * 3).fill(1), 3).setUsage(THREE.DynamicDrawUsage);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', this.pos);
    geometry.setAttribute('color', this.colour);
    const size = diameter / Math.tan((fov * Math.PI) / 360);
    const material = new THREE.PointsMaterial({ size, vertexColors: true, transparent: true, opacity, depthWrite: false });
    // A disc with a stronger rim, cut out of the square point in the shader: no texture to sample
    // (software WebGL pays dearly for texture lookups in 1000 sprites).
    material.onBeforeCompile = (shader) => {
      shader.fragmentShader = shader.fragmentShader.replace('#include <alphatest_fragment>',
        'float rr = length(gl_PointCoord * 2.0 - 1.0);\n if (rr > 1.0) discard;\n diffuseColor.a *= rr > 0.82 ? 2.6 : 1.0;\n#include <alphatest_fragment>');
    };
    this.mesh = new THREE.Points(geometry, material);
    this.mesh.frustumCulled = false;
  }
  setColour(i, c) {
    this.colour.array.set([c.r, c.g, c.b], 3 * i);
    this.colour.needsUpdate = true;
  }
  place(i, x, y, z) { this.pos.array.set([x, y, z], 3 * i); }
  commit() { this.pos.needsUpdate = true; }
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
  const zone = new THREE.MeshBasicMaterial({ color: 0xd04040, transparent: true, opacity: 0.08, depthWrite: false, side: THREE.DoubleSide });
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
      // The zone's outline: a circle at the ground and at the top.
      const v = [];
      for (const z of [-h / 2, h / 2])
        for (let k = 0; k < 48; ++k) {
          const a0 = (k / 48) * 2 * Math.PI, a1 = ((k + 1) / 48) * 2 * Math.PI, rr = o.radius + D;
          v.push(rr * Math.cos(a0), rr * Math.sin(a0), z, rr * Math.cos(a1), rr * Math.sin(a1), z);
        }
      const ring = new THREE.BufferGeometry();
      ring.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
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

//! Text labels as one mesh over one texture (software WebGL pays ~0.2 ms a frame per textured
//! draw: 18 sprites cost 3 ms). Each label {text, at: [x, y, z], height [m], colour, upright}
//! lies on the ground (readable from above), or stands in the x-z plane when upright.
export function labels(list) {
  const px = 40, pad = 6, rowH = px + 2 * pad, width = 1024;
  const canvas = document.createElement('canvas');
  const g = canvas.getContext('2d');
  g.font = `${px}px sans-serif`;
  let x = 0, y = 0;
  const placed = list.map((l) => {
    const w = Math.ceil(g.measureText(l.text).width) + 2 * pad;
    if (x + w > width) { x = 0; y += rowH; }
    const p = { ...l, u: x, v: y, w };
    x += w;
    return p;
  });
  canvas.width = width;
  canvas.height = y + rowH;
  g.font = `${px}px sans-serif`;
  g.textBaseline = 'middle';
  for (const p of placed) {
    g.fillStyle = p.colour || '#667';
    g.fillText(p.text, p.u + pad, p.v + rowH / 2);
  }
  const pos = [], uv = [], index = [];
  for (const p of placed) {
    const hw = (p.height * p.w) / rowH / 2, hh = p.height / 2, [cx, cy, cz] = p.at;
    const u0 = p.u / width, u1 = (p.u + p.w) / width, v0 = 1 - (p.v + rowH) / canvas.height, v1 = 1 - p.v / canvas.height;
    const base = pos.length / 3;
    const corners = p.upright
      ? [[cx - hw, cy, cz - hh], [cx + hw, cy, cz - hh], [cx + hw, cy, cz + hh], [cx - hw, cy, cz + hh]]
      : [[cx - hw, cy - hh, cz], [cx + hw, cy - hh, cz], [cx + hw, cy + hh, cz], [cx - hw, cy + hh, cz]];
    for (const c of corners) pos.push(...c);
    uv.push(u0, v0, u1, v0, u1, v1, u0, v1);
    index.push(base, base + 1, base + 2, base, base + 2, base + 3);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  geometry.setAttribute('uv', new THREE.Float32BufferAttribute(uv, 2));
  geometry.setIndex(index);
  const map = new THREE.CanvasTexture(canvas);
  map.colorSpace = THREE.SRGBColorSpace;
  map.anisotropy = 4;
  return new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ map, transparent: true, depthWrite: false, side: THREE.DoubleSide }));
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
  const h = cell * 0.16, list = [];
  for (let x = x0; x <= x1 + 1e-9; x += cell) list.push({ text: `${+x.toFixed(2)}`, at: [x, y0 - 0.8 * h, 0.003], height: h });
  for (let y = y0; y <= y1 + 1e-9; y += cell) list.push({ text: `${+y.toFixed(2)}`, at: [x0 - 1.4 * h, y, 0.003], height: h });
  list.push({ text: 'x [m]', at: [cell * 1.35, 0, 0.003], height: 1.3 * h, colour: '#c33' });
  list.push({ text: 'y', at: [0, cell * 1.2, 0.003], height: 1.3 * h, colour: '#393' });
  list.push({ text: 'z', at: [0, 0, cell * 1.2], height: 1.3 * h, colour: '#33c', upright: true });
  group.add(labels(list));
  group.userData.cell = cell;
  return group;
}
