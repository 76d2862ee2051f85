// The replay page (fmpc view): decodes the run embedded in the page, builds the scene, runs the
// controls and the frame loop, and exposes window.fmpcReplay for tests and users' own tooling:
//   ready, steps (records), agents, time [s] and step (record index) of the shown frame,
//   setStep(k[, draw]) (drawn at once unless draw is false), positions() ([[x, y, z], ...] at the
//   shown record, exactly trajectory.csv's values),
//   fps() (frames drawn per second over the last two seconds), and beyond the list:
//   play(), pause(), playing, setSpeed(s), frames(), screenPositions(), stepNumbers, error.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { decodeReplay } from './decode.js';
import { Panel } from './panel.js';
import { agentColour, quadcopterGeometry, SwarmMesh, ZonePoints, lineBuffer, obstacles, workspaceBox, ground } from './scene.js';

const api = { ready: false, error: null, steps: 0, agents: 0 };
window.fmpcReplay = api;

const $ = (id) => document.getElementById(id);
const STATUS = ['optimal', 'relaxed', 'fallback', 'uncontrolled'];

function fail(e) {
  api.error = String(e && e.stack ? e.stack : e);
  $('error').style.display = 'block';
  $('error').textContent = 'fmpc replay: ' + api.error;
  console.error('fmpc replay:', e);
}

function start() {
  const meta = JSON.parse($('fmpc-meta').textContent);
  const data = decodeReplay(meta, $('fmpc-data').textContent);
  $('fmpc-data').textContent = '';  // the decoded arrays replace the text
  const n = meta.agents, R = meta.records, time = meta.time;
  const X = data.positions;  // [m], (R x n x 3)
  const D = meta.safety_distance, E = meta.max_distance;
  const planar = meta.plane === 'xy';
  const big = n > 200;

  // Bounds of everything that flies or stands, for the grid and the camera.
  const lo = new THREE.Vector3(Infinity, Infinity, 0), hi = new THREE.Vector3(-Infinity, -Infinity, 0.5);
  for (let k = 0; k < X.length; k += 3) {
    lo.x = Math.min(lo.x, X[k]); lo.y = Math.min(lo.y, X[k + 1]); lo.z = Math.min(lo.z, X[k + 2]);
    hi.x = Math.max(hi.x, X[k]); hi.y = Math.max(hi.y, X[k + 1]); hi.z = Math.max(hi.z, X[k + 2]);
  }
  for (const o of meta.obstacles) {
    const c = o.type === 'box' ? o.min : o.center, d = o.type === 'box' ? o.max : o.center;
    const r = o.radius || 0;
    lo.x = Math.min(lo.x, c[0] - r); lo.y = Math.min(lo.y, c[1] - r);
    hi.x = Math.max(hi.x, d[0] + r); hi.y = Math.max(hi.y, d[1] + r);
  }
  lo.x -= D; lo.y -= D; hi.x += D; hi.y += D;
  const top = hi.z + 0.5;

  // Renderer, camera, controls. Software WebGL (SwiftShader) is the design point for big swarms:
  // no antialiasing and pixel ratio 1 there.
  const canvas = $('view');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: !big, powerPreference: 'high-performance' });
  renderer.setPixelRatio(big ? 1 : Math.min(window.devicePixelRatio || 1, 2));
  renderer.setClearColor(0xf4f5f7);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.02, 5000);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, canvas);
  controls.enableDamping = false;
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8890a0, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(-3, -5, 10);
  scene.add(sun);
  scene.add(ground(lo, hi));
  scene.add(obstacles(meta.obstacles, D, top));
  if (meta.workspace) scene.add(workspaceBox(meta.workspace));

  function resetCamera() {
    const centre = lo.clone().add(hi).multiplyScalar(0.5);
    const size = Math.max(hi.x - lo.x, hi.y - lo.y, (hi.z - lo.z) * 1.5, 1);
    const dist = size / (2 * Math.tan((camera.fov * Math.PI) / 360)) * 1.15;
    const dir = new THREE.Vector3(-0.45, -0.75, 0.62).normalize();
    camera.position.copy(centre).addScaledVector(dir, dist);
    controls.target.copy(centre);
    controls.update();
    dirty = true;
  }

  // Quadcopters: one mesh of n copies; safety zones: another (discs in x-y, spheres in 3-D).
  const colours = Array.from({ length: n }, (_, i) => agentColour(i, n));
  const span = Math.min(0.5, Math.max(0.1, 0.6 * D));
  const quads = new SwarmMesh(quadcopterGeometry(span, big), new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide }), n);
  colours.forEach((c, i) => quads.setColour(i, c));
  scene.add(quads.mesh);
  // Big swarms: zones as round sprites (one point each; software WebGL pays per primitive).
  let zoneMesh;
  if (big) {
    zoneMesh = new ZonePoints(n, D, camera.fov, planar ? 0.22 : 0.14);
  } else {
    const zoneGeometry = planar ? new THREE.CircleGeometry(D / 2, 28) : new THREE.IcosahedronGeometry(D / 2, 2);
    zoneGeometry.deleteAttribute('normal');
    zoneMesh = new SwarmMesh(zoneGeometry, new THREE.MeshBasicMaterial({ vertexColors: true, transparent: true, opacity: planar ? 0.22 : 0.14, depthWrite: false, side: THREE.DoubleSide }), n);
  }
  const zones = zoneMesh.mesh;
  scene.add(zones);
  const zoneState = new Int8Array(n).fill(-1);  // colour shown: 0 clear, 1 closer than D
  const zoneOk = new THREE.Color(0x5b8def), zoneBad = new THREE.Color(0xff1a1a);

  // Links, trails and plans: one line buffer each.
  const edges = meta.edges;
  const links = lineBuffer(Math.max(1, edges.length));
  links.visible = meta.connectivity && edges.length > 0;
  scene.add(links);
  const maxTrail = Math.max(1, Math.min(R, Math.ceil(600 / meta.dt)));
  let trailSeconds = meta.trail_seconds || 5;
  let trails = lineBuffer(1);
  scene.add(trails);
  const H = data.plans ? data.plans.horizon : 0;
  const plans = lineBuffer(Math.max(1, n * H), 0.55);
  plans.visible = false;
  scene.add(plans);

  const background = new THREE.Color(0xf4f5f7);

  // Heading of a kinematic quadcopter: the direction of its horizontal velocity, held while it
  // hovers (rigid bodies use their recorded attitude instead).
  let yaw = null;
  if (!data.attitude) {
    yaw = new Float32Array(R * n);
    for (let i = 0; i < n; ++i) {
      let h = NaN;
      for (let r = 0; r + 1 < R && Number.isNaN(h); ++r) {
        const dx = X[((r + 1) * n + i) * 3] - X[(r * n + i) * 3], dy = X[((r + 1) * n + i) * 3 + 1] - X[(r * n + i) * 3 + 1];
        if (Math.hypot(dx, dy) > 0.02 * meta.dt) h = Math.atan2(dy, dx);
      }
      if (Number.isNaN(h)) h = 0;
      for (let r = 0; r < R; ++r) {
        const a = Math.min(r, R - 2), b = a + 1;
        if (a >= 0) {
          const dx = X[(b * n + i) * 3] - X[(a * n + i) * 3], dy = X[(b * n + i) * 3 + 1] - X[(a * n + i) * 3 + 1];
          if (Math.hypot(dx, dy) > 0.05 * meta.dt) h = Math.atan2(dy, dx);
        }
        yaw[r * n + i] = h;
      }
    }
  }

  // Playback state: the shown record r and, while playing, the fraction a towards r + 1.
  let r = 0, a = 0, playTime = time[0], playing = false, speed = 1, dirty = true, lastRecord = -1, follow = -1;
  const current = new Float32Array(n * 3);  // shown positions [m]
  const colliding = new Uint8Array(n);
  const q = new THREE.Quaternion(), q2 = new THREE.Quaternion(), qt = new THREE.Quaternion();
  const v3 = new THREE.Vector3(), axis = new THREE.Vector3(), zAxis = new THREE.Vector3(0, 0, 1);

  function recordAt(t) {
    let lo_ = 0, hi_ = R - 1;
    if (t <= time[0]) return 0;
    if (t >= time[R - 1]) return R - 1;
    while (hi_ - lo_ > 1) {
      const mid = (lo_ + hi_) >> 1;
      if (time[mid] <= t) lo_ = mid; else hi_ = mid;
    }
    return lo_;
  }

  // Who is closer than D to another (collision plane), through a grid of cell D.
  function updateColliding() {
    colliding.fill(0);
    const base = r * n * 3;
    const dist2 = (i, j) => {
      const dx = X[base + 3 * i] - X[base + 3 * j], dy = X[base + 3 * i + 1] - X[base + 3 * j + 1];
      const dz = planar ? 0 : X[base + 3 * i + 2] - X[base + 3 * j + 2];
      return dx * dx + dy * dy + dz * dz;
    };
    const limit = D * D * (1 - 1e-9);
    if (n <= 64) {
      for (let i = 0; i < n; ++i) for (let j = i + 1; j < n; ++j) if (dist2(i, j) < limit) colliding[i] = colliding[j] = 1;
      return;
    }
    const cells = new Map();
    const key = (cx, cy) => cx * 1000003 + cy;
    for (let i = 0; i < n; ++i) {
      const k = key(Math.floor(X[base + 3 * i] / D), Math.floor(X[base + 3 * i + 1] / D));
      let list = cells.get(k);
      if (!list) cells.set(k, (list = []));
      list.push(i);
    }
    for (let i = 0; i < n; ++i) {
      const cx = Math.floor(X[base + 3 * i] / D), cy = Math.floor(X[base + 3 * i + 1] / D);
      for (let ox = -1; ox <= 1; ++ox)
        for (let oy = -1; oy <= 1; ++oy) {
          const list = cells.get(key(cx + ox, cy + oy));
          if (list) for (const j of list) if (j > i && dist2(i, j) < limit) colliding[i] = colliding[j] = 1;
        }
    }
  }

  function rebuildTrails() {
    const W = Math.max(1, Math.min(maxTrail, Math.round(trailSeconds / meta.dt)));
    if (trails.userData.W !== W) {
      scene.remove(trails);
      trails.geometry.dispose();
      trails = lineBuffer(n * W);
      trails.userData.W = W;
      trails.visible = $('trails').checked;
      scene.add(trails);
    }
    const pos = trails.geometry.attributes.position.array, col = trails.geometry.attributes.color.array;
    // At most about 4000 segments in all (software WebGL pays per segment: 12 000 cost 8 ms of
    // CPU a frame): a big swarm's trails join every stride-th record, ending at the shown one.
    const stride = Math.max(1, Math.ceil((n * W) / 4000));
    const first = Math.max(0, r - W);
    let s = 0;
    const c = new THREE.Color();
    for (let i = 0; i < n; ++i) {
      for (let k1 = r; k1 > first; k1 -= stride) {
        const k0 = Math.max(first, k1 - stride), o = s * 6;
        for (let e = 0; e < 2; ++e) {
          const k = e ? k1 : k0, src = (k * n + i) * 3;
          pos[o + 3 * e] = X[src]; pos[o + 3 * e + 1] = X[src + 1]; pos[o + 3 * e + 2] = X[src + 2];
          c.copy(background).lerp(colours[i], 0.15 + 0.85 * (1 - (r - k) / W));
          col[o + 3 * e] = c.r; col[o + 3 * e + 1] = c.g; col[o + 3 * e + 2] = c.b;
        }
        ++s;
      }
    }
    trails.geometry.setDrawRange(0, s * 2);
    trails.geometry.attributes.position.needsUpdate = true;
    trails.geometry.attributes.color.needsUpdate = true;
  }

  function rebuildPlans() {
    if (!data.plans) return;
    const p = data.plans.index[r];
    const g = plans.geometry;
    if (p < 0) { g.setDrawRange(0, 0); return; }
    const pos = g.attributes.position.array, col = g.attributes.color.array, P = data.plans.xyz;
    const c = new THREE.Color();
    let s = 0;
    // At most about 3000 segments (as the trails): a big swarm's plans join every stride-th
    // predicted position, always ending at the last one (x(k + Hp | k)).
    const stride = Math.max(1, Math.ceil((n * H) / 3000));
    for (let i = 0; i < n; ++i) {
      c.copy(colours[i]).lerp(background, 0.6);
      let px = X[(r * n + i) * 3], py = X[(r * n + i) * 3 + 1], pz = X[(r * n + i) * 3 + 2];
      for (let h = Math.min(H - 1, stride - 1); h < H; h = h + stride > H - 1 && h < H - 1 ? H - 1 : h + stride) {
        const src = ((p * n + i) * H + h) * 3, o = s * 6;
        pos[o] = px; pos[o + 1] = py; pos[o + 2] = pz;
        px = P[src]; py = P[src + 1]; pz = P[src + 2];
        pos[o + 3] = px; pos[o + 4] = py; pos[o + 5] = pz;
        for (let e = 0; e < 2; ++e) { col[o + 3 * e] = c.r; col[o + 3 * e + 1] = c.g; col[o + 3 * e + 2] = c.b; }
        ++s;
      }
    }
    g.setDrawRange(0, s * 2);
    g.attributes.position.needsUpdate = true;
    g.attributes.color.needsUpdate = true;
  }

  function onRecordChange() {
    updateColliding();
    for (let i = 0; i < n; ++i)
      if (zoneState[i] !== colliding[i]) {
        zoneMesh.setColour(i, colliding[i] ? zoneBad : zoneOk);
        zoneState[i] = colliding[i];
      }
    if (trails.visible) rebuildTrails();
    if (plans.visible) rebuildPlans();
    const k = meta.step[r];
    $('clock').textContent = `step ${k} (${r + 1} of ${R})   t = ${time[r].toFixed(2)} s   ${speed}x`;
    const red = colliding.reduce((s, c) => s + c, 0);
    $('info').innerHTML = infoLine + `<br>min distance ${fmt(data.minDistance[r])} m (D ${D})` +
      (links.visible ? `, longest link ${fmt(data.longestLink[r])} m (E ${E})` : '') +
      (red ? ` <span class="bad">${red} closer than D</span>` : '');
    $('slider').value = String(r);
    lastRecord = r;
  }

  // The shown positions and orientations (interpolated between records while playing).
  function place() {
    const b = Math.min(r + 1, R - 1), w = playing ? a : 0;
    for (let i = 0; i < n; ++i) {
      for (let e = 0; e < 3; ++e) {
        const x0 = X[(r * n + i) * 3 + e], x1 = X[(b * n + i) * 3 + e];
        current[3 * i + e] = x0 + (x1 - x0) * w;
      }
      v3.set(current[3 * i], current[3 * i + 1], current[3 * i + 2]);
      if (data.attitude) {
        const A = data.attitude, s0 = (r * n + i) * 4, s1 = (b * n + i) * 4;
        q.set(A[s0 + 1], A[s0 + 2], A[s0 + 3], A[s0]);
        if (w > 0) q.slerp(q2.set(A[s1 + 1], A[s1 + 2], A[s1 + 3], A[s1]), w);
      } else {
        // Kinematic: heading along the velocity, tilted into it by up to 20 degrees at full speed.
        const a0 = Math.min(r, R - 2), b0 = Math.max(0, a0) + 1;
        let vx = 0, vy = 0;
        if (R > 1) {
          vx = (X[(b0 * n + i) * 3] - X[(Math.max(0, a0) * n + i) * 3]) / meta.dt;
          vy = (X[(b0 * n + i) * 3 + 1] - X[(Math.max(0, a0) * n + i) * 3 + 1]) / meta.dt;
        }
        q.setFromAxisAngle(zAxis, yaw[r * n + i]);
        const speedXY = Math.hypot(vx, vy);
        if (speedXY > 1e-6) {
          axis.set(-vy / speedXY, vx / speedXY, 0);
          qt.setFromAxisAngle(axis, Math.min(0.35, (0.35 * speedXY) / Math.max(1e-6, meta.velocity_limit)));
          q.premultiply(qt);
        }
      }
      quads.place(i, v3.x, v3.y, v3.z, q);
      if (zones.visible) zoneMesh.place(i, v3.x, v3.y, v3.z, null);
    }
    quads.commit();
    if (zones.visible) zoneMesh.commit();
    if (links.visible) {
      const g = links.geometry, pos = g.attributes.position.array, col = g.attributes.color.array;
      const c = new THREE.Color();
      edges.forEach(([i, j], s) => {
        const o = s * 6;
        for (let e = 0; e < 3; ++e) { pos[o + e] = current[3 * i + e]; pos[o + 3 + e] = current[3 * j + e]; }
        const d = Math.hypot(current[3 * i] - current[3 * j], current[3 * i + 1] - current[3 * j + 1], current[3 * i + 2] - current[3 * j + 2]);
        const f = Math.min(1, d / E);
        if (d > E) c.setRGB(0.85, 0, 0.6); else c.setHSL((1 - f) * 0.33, 0.9, 0.42);
        for (let e = 0; e < 2; ++e) { col[o + 3 * e] = c.r; col[o + 3 * e + 1] = c.g; col[o + 3 * e + 2] = c.b; }
      });
      g.setDrawRange(0, edges.length * 2);
      g.attributes.position.needsUpdate = true;
      g.attributes.color.needsUpdate = true;
    }
    if (follow >= 0) {
      v3.set(current[3 * follow], current[3 * follow + 1], current[3 * follow + 2]);
      const delta = v3.clone().sub(controls.target);
      controls.target.add(delta);
      camera.position.add(delta);
    }
  }

  // Frame counter: the timestamps of the last frames drawn.
  const stamps = new Float64Array(240);
  let frames = 0;
  function fps() {
    const count = Math.min(frames, stamps.length);
    if (count < 2) return 0;
    const last = stamps[(frames - 1) % stamps.length];
    let k = 1, first = last;
    while (k < count) {
      const s = stamps[(frames - 1 - k) % stamps.length];
      if (last - s > 2000) break;
      first = s;
      ++k;
    }
    return last > first ? ((k - 1) * 1000) / (last - first) : 0;
  }

  function show(record, fraction) {
    r = record;
    a = fraction;
    if (r !== lastRecord) onRecordChange();
    dirty = true;
  }

  const cost = { place: 0, render: 0, count: 0 };  // [ms] of the page's own work per frame
  let panelRecord = -1;
  function draw() {
    const t0 = performance.now();
    place();
    controls.update();
    const t1 = performance.now();
    renderer.render(scene, camera);
    if (panelRecord !== r) {  // the cursor moves with the record: a 2-D canvas redrawn ~10 times a second at 1x
      panel.draw(time[r]);
      panelRecord = r;
    }
    const t2 = performance.now();
    cost.place += t1 - t0;
    cost.render += t2 - t1;
    ++cost.count;
    stamps[frames % stamps.length] = performance.now();
    ++frames;
    dirty = false;
  }

  let lastNow = null;
  function frame(now) {
    requestAnimationFrame(frame);
    if (playing) {
      if (lastNow !== null) playTime += ((now - lastNow) / 1000) * speed;
      if (playTime >= time[R - 1]) { playTime = time[R - 1]; setPlaying(false); }
      const k = recordAt(playTime);
      const span_ = k + 1 < R ? time[k + 1] - time[k] : 1;
      show(k, k + 1 < R ? Math.min(1, Math.max(0, (playTime - time[k]) / span_)) : 0);
    }
    lastNow = now;
    if (hover) pick();
    if (dirty || playing) draw();
  }

  function setPlaying(on) {
    if (on && r >= R - 1) { r = 0; playTime = time[0]; }
    playing = on;
    if (on) playTime = time[r] + a * (r + 1 < R ? time[r + 1] - time[r] : 0);
    else a = 0;
    lastNow = null;
    $('play').innerHTML = on ? '&#x275A;&#x275A;' : '&#x25B6;';
    dirty = true;
  }

  function setStep(k, drawNow = true) {
    const kk = Math.max(0, Math.min(R - 1, Math.round(Number(k) || 0)));
    playTime = time[kk];
    show(kk, 0);
    if (drawNow) draw();  // synchronously: a screenshot right after setStep shows this step
  }

  function setSpeed(s) {
    const options = [0.25, 0.5, 1, 2, 4, 8];
    speed = options.reduce((best, o) => (Math.abs(o - s) < Math.abs(best - s) ? o : best), 1);
    $('speed').value = String(speed);
    lastRecord = -1;
    show(r, a);
  }

  // Hover: the nearest quadcopter on screen within 14 px shows its id.
  let hover = null;
  const tip = $('tip');
  canvas.addEventListener('pointermove', (e) => { hover = { x: e.clientX, y: e.clientY }; });
  canvas.addEventListener('pointerleave', () => { hover = null; tip.style.display = 'none'; });
  function screenPositions() {
    const w = canvas.clientWidth, h = canvas.clientHeight, out = [];
    camera.updateMatrixWorld();
    for (let i = 0; i < n; ++i) {
      v3.set(current[3 * i], current[3 * i + 1], current[3 * i + 2]).project(camera);
      out.push([((v3.x + 1) / 2) * w, ((1 - v3.y) / 2) * h, v3.z]);
    }
    return out;
  }
  function pick() {
    const sp = screenPositions();
    let best = -1, bestD = 14;
    sp.forEach(([x, y, z], i) => {
      const d = Math.hypot(x - hover.x, y - hover.y);
      if (z < 1 && d < bestD) { bestD = d; best = i; }
    });
    if (best < 0) { tip.style.display = 'none'; return; }
    const p = (r * n + best) * 3;
    tip.textContent = `quadcopter ${best}${meta.controlled[best] ? '' : ' (uncontrolled)'}\n` +
      `x ${X[p].toFixed(3)}  y ${X[p + 1].toFixed(3)}  z ${X[p + 2].toFixed(3)} m\n${STATUS[data.status[r * n + best]] || ''}`;
    tip.style.left = `${hover.x + 12}px`;
    tip.style.top = `${hover.y + 12}px`;
    tip.style.display = 'block';
  }

  function resize() {
    const w = window.innerWidth, h = window.innerHeight;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    panel.resize();
    panelRecord = -1;
    dirty = true;
  }

  // Controls.
  const panel = new Panel($('panel'), time, data.minDistance, data.longestLink, D, E, meta.connectivity, (t) => {
    playTime = t;
    show(recordAt(t), 0);
  });
  $('title').textContent = meta.name || 'fmpc replay';
  const s = meta.summary;
  const infoLine = `${n} quadcopters, ${meta.dynamics}, collision plane ${meta.plane}` +
    (s ? `, ${s.success ? 'success' : 'failure'}` + (s.converged_step !== null && s.converged_step !== undefined ? ` (converged at step ${s.converged_step})` : '') : '') +
    (data.plans ? '' : `<br>plans: ${meta.plans_note || 'none'}`);
  $('slider').max = String(R - 1);
  $('slider').addEventListener('input', () => setStep(+$('slider').value));
  $('play').addEventListener('click', () => setPlaying(!playing));
  $('forward').addEventListener('click', () => setStep(r + 1));
  $('back').addEventListener('click', () => setStep(r - 1));
  $('first').addEventListener('click', () => setStep(0));
  $('speed').addEventListener('change', () => setSpeed(+$('speed').value));
  $('trailSeconds').value = String(trailSeconds);
  $('trailSeconds').addEventListener('change', () => {
    trailSeconds = Math.max(0.5, +$('trailSeconds').value || 5);
    rebuildTrails();
    dirty = true;
  });
  $('trails').addEventListener('change', () => { trails.visible = $('trails').checked; if (trails.visible) rebuildTrails(); dirty = true; });
  $('plans').disabled = !data.plans;
  $('plans').parentElement.title = data.plans ? 'predicted positions of each step (Hp)' : `plans: ${meta.plans_note}`;
  $('plans').addEventListener('change', () => { plans.visible = $('plans').checked; if (plans.visible) rebuildPlans(); dirty = true; });
  $('zones').addEventListener('change', () => { zones.visible = $('zones').checked; dirty = true; });  // placed again by the next draw
  $('links').disabled = !(meta.connectivity && edges.length > 0);
  $('links').checked = links.visible;
  $('links').addEventListener('change', () => { links.visible = $('links').checked; dirty = true; });
  const followSelect = $('follow');
  for (let i = 0; i < n; ++i) followSelect.add(new Option(`quadcopter ${i}`, String(i)));
  followSelect.addEventListener('change', () => { follow = +followSelect.value; dirty = true; });
  $('reset').addEventListener('click', () => { follow = -1; followSelect.value = '-1'; resetCamera(); });
  controls.addEventListener('change', () => { dirty = true; });
  window.addEventListener('resize', resize);
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type === 'number') return;
    const jump = e.shiftKey ? 10 : 1;
    if (e.key === ' ') setPlaying(!playing);
    else if (e.key === 'ArrowRight') setStep(r + jump);
    else if (e.key === 'ArrowLeft') setStep(r - jump);
    else if (e.key === 'Home') setStep(0);
    else if (e.key === 'End') setStep(R - 1);
    else if (e.key === '+' || e.key === '=') setSpeed(speed * 2);
    else if (e.key === '-') setSpeed(speed / 2);
    else if (e.key === 'r') $('reset').click();
    else if (e.key === 't') $('trails').click();
    else if (e.key === 'p') $('plans').click();
    else return;
    e.preventDefault();
    if (e.target instanceof HTMLElement && e.target !== document.body) e.target.blur();
  });

  resize();
  resetCamera();
  show(0, 0);
  draw();

  Object.assign(api, {
    steps: R,
    agents: n,
    stepNumbers: meta.step.slice(),
    setStep,
    positions: () => Array.from({ length: n }, (_, i) => [X[(r * n + i) * 3], X[(r * n + i) * 3 + 1], X[(r * n + i) * 3 + 2]]),
    fps,
    frames: () => frames,
    frameCost: () => ({ place_ms: cost.place / Math.max(1, cost.count), render_ms: cost.render / Math.max(1, cost.count), frames: cost.count,
                        draw_calls: renderer.info.render.calls, triangles: renderer.info.render.triangles, lines: renderer.info.render.lines, points: renderer.info.render.points }),
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    setSpeed,
    screenPositions,
  });
  Object.defineProperty(api, 'time', { get: () => time[r], enumerable: true });
  Object.defineProperty(api, 'step', { get: () => r, enumerable: true });
  Object.defineProperty(api, 'playing', { get: () => playing, enumerable: true });
  requestAnimationFrame(frame);
  api.ready = true;
}

function fmt(v) { return Number.isFinite(v) ? v.toFixed(3) : '-'; }

try {
  start();
} catch (e) {
  fail(e);
}
