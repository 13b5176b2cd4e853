// Hannibal's run viewer: the robot in 3D, the timeline with the gait diagram (figures
// 10-11), the bus lanes and the run's summary, from the JSON endpoints of `hannibal view`
// (docs/contracts.md §9). Replay and live alike: a live run streams new rows over
// /api/stream. Everything comes from this server; nothing from the network.
'use strict';

// --- errors are counted in the DOM (the browser test reads data-errors) ---------------
let jsErrors = 0;
function countError(message) {
  jsErrors += 1;
  document.body.dataset.errors = String(jsErrors);
  document.body.dataset.lastError = String(message).slice(0, 300);
}
window.onerror = (message) => { countError(message); };
window.addEventListener('unhandledrejection', (e) => { countError(e.reason); });

const token = new URLSearchParams(location.search).get('token') || '';
const $ = (id) => document.getElementById(id);

async function api(path, options = {}) {
  const headers = Object.assign({ 'X-Hannibal-Token': token }, options.headers || {});
  const res = await fetch(path, Object.assign({}, options, { headers }));
  let body = null;
  try { body = await res.json(); } catch (e) { body = null; }
  if (!res.ok) throw new Error((body && body.error) || (res.status + ' ' + res.statusText));
  return body;
}

// --- telemetry: chunks of rows, each a Float64Array (NaN for null) ------------------------
const CHUNK = 1000;           // ticks per request
const KEEP_ALL_TICKS = 60000;  // up to this many ticks (10 min) every row is kept; beyond, a cache
const MAX_CHUNKS = 150;

const state = {
  meta: null, col: {}, ncols: 0, ticks: 0, dt: 0.01,
  chunks: new Map(), // chunk index -> {rows: Float64Array, n, used}
  pending: new Set(),
  tick: 0, time: 0, playing: false, speed: 1, follow: true, followLive: true,
  events: [],        // behaviour rising edges {t, host, name}
  eventKeys: new Set(),
  summary: null, utilization: null,
  busCache: new Map(), // whole second -> {frames, at, final}
  finished: false, loadedAll: false, firstRender: false,
};

function chunkOf(k) { return Math.floor(k / CHUNK); }

function storeRows(from, rows) {
  for (let i = 0; i < rows.length; i++) {
    const k = from + i;
    const c = chunkOf(k);
    let chunk = state.chunks.get(c);
    if (!chunk) {
      chunk = { rows: new Float64Array(CHUNK * state.ncols).fill(NaN), n: 0, used: performance.now() };
      state.chunks.set(c, chunk);
    }
    const row = rows[i];
    const off = (k - c * CHUNK) * state.ncols;
    for (let j = 0; j < state.ncols; j++) {
      const v = row[j];
      chunk.rows[off + j] = (v === null || v === undefined) ? NaN : v;
    }
    chunk.n = Math.max(chunk.n, k - c * CHUNK + 1);
  }
  if (rows.length > 0) scanEvents(from, from + rows.length);
}

function hasRow(k) {
  const chunk = state.chunks.get(chunkOf(k));
  return !!chunk && (k - chunkOf(k) * CHUNK) < chunk.n;
}

// The value of column `name` at tick k (NaN if not loaded).
function val(k, name) {
  const j = state.col[name];
  if (j === undefined) return NaN;
  const c = chunkOf(k);
  const chunk = state.chunks.get(c);
  if (!chunk || (k - c * CHUNK) >= chunk.n) return NaN;
  chunk.used = performance.now();
  return chunk.rows[(k - c * CHUNK) * state.ncols + j];
}

async function loadChunk(c) {
  if (state.pending.has(c) || (state.chunks.has(c) && state.chunks.get(c).n === CHUNK)) return;
  const from = c * CHUNK;
  const to = Math.min(state.ticks, from + CHUNK);
  if (from >= to) return;
  state.pending.add(c);
  try {
    const r = await api(`/api/telemetry?from=${from}&to=${to}`);
    storeRows(r.from, r.rows);
    evict();
  } finally {
    state.pending.delete(c);
  }
}

function evict() {
  if (state.ticks <= KEEP_ALL_TICKS || state.chunks.size <= MAX_CHUNKS) return;
  const near = chunkOf(state.tick);
  const order = [...state.chunks.entries()].filter(([c]) => Math.abs(c - near) > 2)
    .sort((a, b) => a[1].used - b[1].used);
  while (state.chunks.size > MAX_CHUNKS && order.length > 0) state.chunks.delete(order.shift()[0]);
}

// Rows around the cursor for a long run (the short ones are all loaded at start).
function ensureAround(k) {
  const c = chunkOf(k);
  for (const d of [0, 1, -1, 2, -2]) {
    const cc = c + d;
    if (cc >= 0 && cc * CHUNK < state.ticks && !state.chunks.has(cc)) loadChunk(cc).catch(countError);
  }
}

// Behaviour events: rising edges of each host's `*_behaviours` bits (bit i =
// meta.behaviours[i], controller::kBehaviours).
function scanEvents(from, to) {
  const hosts = state.meta.legs.concat(['body']);
  for (const host of hosts) {
    const name = host + '_behaviours';
    if (state.col[name] === undefined) continue;
    for (let k = Math.max(1, from); k < to; k++) {
      const prev = val(k - 1, name);
      const cur = val(k, name);
      if (isNaN(prev) || isNaN(cur)) continue;
      const rising = cur & ~prev;
      if (!rising) continue;
      for (let b = 0; b < state.meta.behaviours.length; b++) {
        const key = k + ':' + host + ':' + b;  // rows may come twice (a stream reconnects)
        if (!(rising & (1 << b)) || state.eventKeys.has(key)) continue;
        state.eventKeys.add(key);
        state.events.push({ t: k * state.dt, k, host, name: state.meta.behaviours[b] });
      }
    }
  }
}

// --- the 3D scene ---------------------------------------------------------------------
const scene3 = {};

function initScene() {
  const canvas = $('scene');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x2a3038);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 200);
  camera.up.set(0, 0, 1);  // REP 103: z up
  camera.position.set(-0.7, -0.9, 0.55);
  const controls = new THREE.OrbitControls(camera, canvas);
  controls.target.set(0, 0, 0.1);
  controls.update();
  scene.add(new THREE.HemisphereLight(0xddeeff, 0x445544, 0.8));
  const sun = new THREE.DirectionalLight(0xffffff, 0.7);
  sun.position.set(-2, -3, 5);
  scene.add(sun);
  Object.assign(scene3, { renderer, scene, camera, controls, canvas });
  window.addEventListener('resize', resize);
  resize();
}

function resize() {
  const { renderer, camera, canvas } = scene3;
  const w = canvas.clientWidth || 800;
  const h = canvas.clientHeight || 500;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  for (const id of ['gait', 'bus']) {
    const c = $(id);
    c.width = Math.max(200, c.clientWidth);
  }
}

function buildTerrain(t) {
  const group = new THREE.Group();
  const groundMat = new THREE.MeshLambertMaterial({ color: 0x5d6b58 });
  const featureMat = new THREE.MeshLambertMaterial({ color: 0x9a7b55 });
  for (const b of t.boxes || []) {
    const geo = new THREE.BoxBufferGeometry(2 * b.half[0], 2 * b.half[1], 2 * b.half[2]);
    const mesh = new THREE.Mesh(geo, b.feature < 0 ? groundMat : featureMat);
    mesh.position.set(b.center[0], b.center[1], b.center[2]);
    // pitch tilts local +x up (a rotation about -y), yaw is about +z (terrain.hpp)
    mesh.rotation.set(0, -b.pitch, b.yaw, 'ZYX');
    group.add(mesh);
  }
  for (const h of t.heightfields || []) {
    const pos = new Float32Array(h.nx * h.ny * 3);
    for (let j = 0; j < h.ny; j++) {
      for (let i = 0; i < h.nx; i++) {
        const o = (j * h.nx + i) * 3;
        // 1 mm up, drawn only: the tapered edges would otherwise flicker with the ground
        pos[o] = h.x0 + i * h.dx; pos[o + 1] = h.y0 + j * h.dy; pos[o + 2] = h.z[j * h.nx + i] + 0.001;
      }
    }
    const idx = [];
    for (let j = 0; j + 1 < h.ny; j++) {
      for (let i = 0; i + 1 < h.nx; i++) {
        const a = j * h.nx + i, b = a + 1, c = a + h.nx, d = c + 1;
        idx.push(a, b, c, b, d, c);
      }
    }
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    geo.setIndex(idx);
    geo.computeVertexNormals();
    group.add(new THREE.Mesh(geo, featureMat));
  }
  if (t.flat_ground) {
    const grid = new THREE.GridHelper(20, 200, 0x7d8c76, 0x74836d);
    grid.rotation.x = Math.PI / 2;
    grid.position.z = 0.0005;
    group.add(grid);
  }
  scene3.scene.add(group);
}

function buildRobot(robot) {
  const body = new THREE.Group();
  const box = new THREE.Mesh(
    new THREE.BoxBufferGeometry(robot.body_length, robot.body_width, robot.body_height),
    new THREE.MeshLambertMaterial({ color: 0xb8c2cc }));
  body.add(box);
  const nose = new THREE.Mesh(new THREE.BoxBufferGeometry(0.02, robot.body_width * 0.6, 0.01),
    new THREE.MeshLambertMaterial({ color: 0xd05a2a }));
  nose.position.set(robot.body_length / 2 - 0.01, 0, robot.body_height / 2 + 0.005);
  body.add(nose);
  const spine = new THREE.Group();  // the frame the hips are mounted on (p_body = Ry(spine) p_leg)
  body.add(spine);
  const hips = robot.hips.map((h) => {
    const o = new THREE.Object3D();
    o.position.set(h[0], h[1], h[2]);
    spine.add(o);
    const yoke = new THREE.Mesh(new THREE.SphereBufferGeometry(robot.thigh_radius * 1.6, 10, 8),
      new THREE.MeshLambertMaterial({ color: 0x556070 }));
    o.add(yoke);
    return o;
  });
  scene3.scene.add(body);
  const unitCyl = new THREE.CylinderBufferGeometry(1, 1, 1, 10);
  const legs = robot.hips.map(() => {
    const thigh = new THREE.Mesh(unitCyl, new THREE.MeshLambertMaterial({ color: 0x8793a0 }));
    const shank = new THREE.Mesh(unitCyl, new THREE.MeshLambertMaterial({ color: 0xc8ced6 }));
    const foot = new THREE.Mesh(new THREE.SphereBufferGeometry(robot.foot_radius, 14, 10),
      new THREE.MeshLambertMaterial({ color: 0x44cc55 }));
    scene3.scene.add(thigh, shank, foot);
    return { thigh, shank, foot };
  });
  const trailGeo = new THREE.BufferGeometry();
  const trail = new THREE.Line(trailGeo, new THREE.LineBasicMaterial({ color: 0xe0c060 }));
  scene3.scene.add(trail);
  Object.assign(scene3, { body, spine, hips, legs, robot, trail, trailGeo, trailTicks: -1 });
}

const Y_AXIS = new THREE.Vector3(0, 1, 0);
function placeSegment(mesh, a, b, radius) {
  const d = new THREE.Vector3().subVectors(b, a);
  const len = d.length();
  mesh.visible = len > 1e-6;
  if (!mesh.visible) return;
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.scale.set(radius, len, radius);
  mesh.quaternion.setFromUnitVectors(Y_AXIS, d.normalize());
}

function updateRobot(k) {
  if (!scene3.body || !hasRow(k)) return;
  const x = val(k, 'x'), y = val(k, 'y'), z = val(k, 'z');
  scene3.body.position.set(x, y, z);
  scene3.body.rotation.set(val(k, 'roll'), val(k, 'pitch'), val(k, 'yaw'), 'ZYX');
  const spine = val(k, 'spine');
  scene3.spine.rotation.set(0, isNaN(spine) ? 0 : spine, 0);
  scene3.body.updateMatrixWorld(true);
  const r = scene3.robot;
  state.meta.legs.forEach((leg, i) => {
    const hip = scene3.hips[i].getWorldPosition(new THREE.Vector3());
    const foot = new THREE.Vector3(val(k, leg + '_foot_x'), val(k, leg + '_foot_y'), val(k, leg + '_foot_z'));
    const l = scene3.legs[i];
    if (isNaN(foot.x)) { l.thigh.visible = l.shank.visible = l.foot.visible = false; return; }
    l.foot.visible = true;
    // the leg is straight: the outer tube from the hip, the inner tube on to the foot
    const dir = new THREE.Vector3().subVectors(foot, hip);
    const len = dir.length();
    const knee = hip.clone().addScaledVector(dir, Math.min(1, r.thigh_length / Math.max(len, 1e-9)));
    placeSegment(l.thigh, hip, knee, r.thigh_radius);
    placeSegment(l.shank, knee, foot, r.shank_radius);
    l.foot.position.copy(foot);
    const contact = val(k, leg + '_contact') === 1;
    l.foot.material.color.setHex(contact ? 0x44dd55 : 0xff7043);
  });
  if (state.follow) {
    const t = scene3.controls.target;
    const delta = new THREE.Vector3(x - t.x, y - t.y, 0);
    t.add(delta);
    scene3.camera.position.add(delta);
  }
}

function updateTrail() {
  const n = Math.min(state.ticks, KEEP_ALL_TICKS);
  if (n === scene3.trailTicks) return;
  const pts = [];
  for (let k = 0; k < n; k += 5) {
    const x = val(k, 'x');
    if (!isNaN(x)) pts.push(x, val(k, 'y'), 0.002);
  }
  scene3.trailGeo.setAttribute('position', new THREE.Float32BufferAttribute(pts, 3));
  scene3.trailGeo.computeBoundingSphere();
  scene3.trailTicks = n;
}

function render() {
  scene3.controls.update();
  scene3.renderer.render(scene3.scene, scene3.camera);
}

// The browser test's check that the robot was drawn: the variance of the canvas's luminance.
function canvasVariance() {
  const gl = scene3.renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let n = 0, sum = 0, sum2 = 0;
  for (let i = 0; i < px.length; i += 4 * 7) {
    const l = 0.299 * px[i] + 0.587 * px[i + 1] + 0.114 * px[i + 2];
    sum += l; sum2 += l * l; n++;
  }
  const mean = sum / n;
  return sum2 / n - mean * mean;
}

// --- the gait diagram (figures 10-11) and its markers ------------------------------------
const STATUS_COLOURS = {
  delivered: '#4caf50', corrupted: '#e6c229', duplicate: '#42a5f5', corrupt_detected: '#ab47bc',
  lost: '#ef5350', nacked: '#ff9800', dropped_queue: '#8d6e63', partitioned: '#78909c',
  sender_absent: '#546e7a', rejected: '#ec407a', queued: '#9e9e9e',
};
const BEHAVIOUR_COLOURS = ['#ffd54f', '#4dd0e1', '#ba68c8', '#81c784', '#f06292', '#ff8a65',
  '#e57373', '#90a4ae', '#f44336', '#7986cb'];

function gaitWindow() {
  const total = Math.max(state.ticks, 1) * state.dt;
  if (total <= 30) return [0, Math.max(total, state.dt)];
  const w = 20;
  const t0 = Math.min(Math.max(0, state.time - w / 2), total - w);
  return [t0, t0 + w];
}

function drawGait() {
  const c = $('gait');
  const g = c.getContext('2d');
  const W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const left = 46, top = 30, rowH = (H - top - 6) / 7;
  const [t0, t1] = gaitWindow();
  const X = (t) => left + (t - t0) / (t1 - t0) * (W - left - 4);
  const legs = state.meta.legs;
  g.font = '11px sans-serif';
  g.textBaseline = 'middle';
  const k0 = Math.max(0, Math.floor(t0 / state.dt)), k1 = Math.min(state.ticks, Math.ceil(t1 / state.dt) + 1);
  const step = Math.max(1, Math.floor((k1 - k0) / (W - left)));
  legs.forEach((leg, i) => {
    const y = top + i * rowH;
    g.fillStyle = '#9fb3c8';
    g.fillText(leg, 6, y + rowH / 2);
    // dark bar: foot in contact (support); orange, raised: the recovery phase excited
    for (let k = k0; k < k1; k += step) {
      const x = X(k * state.dt), w = Math.max(1, X((k + step) * state.dt) - x);
      if (val(k, leg + '_contact') === 1) { g.fillStyle = '#5f7d95'; g.fillRect(x, y + rowH * 0.45, w, rowH * 0.45); }
      if (val(k, leg + '_recovery') === 1) { g.fillStyle = '#ffa726'; g.fillRect(x, y + rowH * 0.1, w, rowH * 0.25); }
    }
  });
  const by = top + 6 * rowH;
  g.fillStyle = '#9fb3c8';
  g.fillText('events', 2, by + rowH / 2);
  for (const e of state.events) {
    if (e.t < t0 || e.t > t1) continue;
    const row = e.host === 'body' ? 6 : legs.indexOf(e.host);
    const b = state.meta.behaviours.indexOf(e.name);
    g.fillStyle = BEHAVIOUR_COLOURS[b % BEHAVIOUR_COLOURS.length];
    const x = X(e.t), y = top + row * rowH + rowH / 2;
    g.beginPath(); g.moveTo(x, y - 4); g.lineTo(x + 4, y); g.lineTo(x, y + 4); g.lineTo(x - 4, y); g.fill();
  }
  // markers: commands (blue: the scenario's and the driven ones of commands.csv) and
  // faults (red) on the top strip; the DOM counts what was drawn (the browser test)
  const marker = (t, colour, label) => {
    if (t < t0 || t > t1) return 0;
    const x = X(t);
    g.strokeStyle = colour; g.globalAlpha = 0.6;
    g.beginPath(); g.moveTo(x, top - 4); g.lineTo(x, H); g.stroke();
    g.globalAlpha = 1; g.fillStyle = colour; g.fillText(label, x + 3, 21);
    return 1;
  };
  let commandMarkers = 0, faultMarkers = 0, eventMarkers = 0;
  for (const cmd of state.meta.commands) {
    const what = [cmd.gait, cmd.direction, cmd.turn !== undefined ? 'turn ' + cmd.turn : ''].filter(Boolean);
    if (cmd.source && cmd.source !== 'scenario') what.push('(' + cmd.source + ')');
    commandMarkers += marker(cmd.t, '#64b5f6', what.join(' '));
  }
  for (const f of state.meta.faults) faultMarkers += marker(f.t, '#ef5350', f.text);
  for (const e of state.events) if (e.t >= t0 && e.t <= t1) eventMarkers++;
  document.body.dataset.commandMarkers = String(commandMarkers);
  document.body.dataset.faultMarkers = String(faultMarkers);
  document.body.dataset.behaviourMarkers = String(eventMarkers);
  // legend, right to left
  let lx = W - 4;
  const legend = (text, colour, h) => {
    lx -= g.measureText(text).width;
    g.fillStyle = '#9fb3c8'; g.fillText(text, lx, 8);
    if (colour) { lx -= 18; g.fillStyle = colour; g.fillRect(lx, 8 - h / 2, 14, h); }
    lx -= 14;
  };
  legend('◆ a behaviour became active', null, 0);
  legend('recovery phase', '#ffa726', 4);
  legend('foot on the ground', '#5f7d95', 7);
  // the cursor
  g.strokeStyle = '#fff'; g.lineWidth = 1.5;
  g.beginPath(); g.moveTo(X(state.time), top - 6); g.lineTo(X(state.time), H); g.stroke();
  g.lineWidth = 1;
  // seconds
  g.fillStyle = '#67737f';
  const every = (t1 - t0) > 12 ? 2 : ((t1 - t0) > 4 ? 1 : 0.5);
  for (let t = Math.ceil(t0 / every) * every; t <= t1; t += every) g.fillRect(X(t), H - 4, 1, 4);
}

// --- the bus: a lane per node, frames in their t_start..t_end, colour by status ------------
async function busFrames(t0, t1) {
  const out = [];
  const latest = state.ticks * state.dt;
  for (let s = Math.floor(t0); s <= Math.floor(t1); s++) {
    if (s < 0) continue;
    let entry = state.busCache.get(s);
    const stale = entry && !entry.final && performance.now() - entry.at > 1000;
    if (!entry || stale) {
      if (!entry) { entry = { frames: [], at: 0, final: false, loading: false }; state.busCache.set(s, entry); }
      if (!entry.loading) {
        entry.loading = true;
        api(`/api/bus?t0=${s}&t1=${s + 1}`).then((r) => {
          entry.frames = r.frames; entry.at = performance.now(); entry.loading = false;
          entry.final = state.finished || (s + 2) < state.ticks * state.dt;
        }).catch((e) => { entry.loading = false; entry.at = performance.now(); countError(e); });
      }
    }
    for (const f of entry.frames) out.push(f);
  }
  void latest;
  return out;
}

function drawBus() {
  const c = $('bus');
  const g = c.getContext('2d');
  const W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const win = parseFloat($('bus-window').value);
  const t0 = state.time - win / 2, t1 = state.time + win / 2;
  const left = 46, top = 4, utilH = 22, laneH = (H - top - utilH - 6) / 7;
  const X = (t) => left + (t - t0) / (t1 - t0) * (W - left - 4);
  const nodes = state.meta.nodes;
  const laneY = (name) => top + nodes.indexOf(name) * laneH;
  g.font = '11px sans-serif'; g.textBaseline = 'middle';
  nodes.forEach((n, i) => {
    g.fillStyle = i % 2 ? '#1f242b' : '#23282f';
    g.fillRect(left, top + i * laneH, W - left, laneH);
    g.fillStyle = '#9fb3c8';
    g.fillText(n, 6, top + i * laneH + laneH / 2);
  });
  busFrames(t0, t1).then(() => {});
  const frames = [];
  for (let s = Math.floor(t0); s <= Math.floor(t1); s++) {
    const e = state.busCache.get(s);
    if (e) for (const f of e.frames) frames.push(f);
  }
  // [t_queued, t_start, t_end, src, dst, wire, value, status]
  for (const f of frames) {
    const colour = STATUS_COLOURS[f[7]] || '#ccc';
    const src = nodes.indexOf(f[3]);
    if (src < 0) continue;
    const ys = top + src * laneH;
    if (f[1] === null) {  // never on the bus: a cross at its queueing time
      if (f[0] < t0 || f[0] > t1) continue;
      g.strokeStyle = colour; const x = X(f[0]);
      g.beginPath(); g.moveTo(x - 3, ys + 3); g.lineTo(x + 3, ys + laneH - 3);
      g.moveTo(x + 3, ys + 3); g.lineTo(x - 3, ys + laneH - 3); g.stroke();
      continue;
    }
    if (f[2] < t0 || f[1] > t1) continue;
    const x0 = X(f[1]), x1 = Math.max(x0 + 1.5, X(f[2]));
    g.fillStyle = colour;
    g.fillRect(x0, ys + 2, x1 - x0, laneH - 4);
    // where it went: a tick in the receiver's lane (every lane for a broadcast)
    const dsts = f[4] === 'all' ? nodes.filter((n) => n !== f[3]) : [f[4]];
    g.globalAlpha = 0.55;
    for (const d of dsts) {
      if (nodes.indexOf(d) < 0) continue;
      g.fillRect(x1 - 1.5, laneY(d) + laneH * 0.3, 1.5, laneH * 0.4);
    }
    g.globalAlpha = 1;
  }
  // utilisation per bus duty window (the bar under the lanes; the cursor's window
  // highlighted, the duty cap a line across it)
  const uy = H - utilH - 2;
  g.fillStyle = '#9fb3c8'; g.fillText('util', 6, uy + utilH / 2);
  const util = state.utilization;
  const rows = util ? util.rows : [];
  const w = util && util.window_s > 0 ? util.window_s : 1;
  const cap = util && util.duty_cap < 1 ? util.duty_cap : null;
  const full = Math.max(0.35, cap === null ? 0 : cap * 1.15);
  const cur = Math.floor(state.time / w);
  for (const r of rows) {
    const s = r[0];
    if (s + w < t0 || s > t1) continue;
    const x0 = Math.max(left, X(s)), x1 = Math.min(W - 4, X(s + w));
    const u = Math.min(full, r[1] || 0);
    g.fillStyle = Math.round(s / w) === cur ? '#ffb74d' : '#607d8b';
    g.fillRect(x0, uy + utilH * (1 - u / full), Math.max(1, x1 - x0 - 1), utilH * u / full);
  }
  if (cap !== null) {
    g.strokeStyle = '#ef5350';
    const yc = uy + utilH * (1 - cap / full);
    g.beginPath(); g.moveTo(left, yc); g.lineTo(W - 4, yc); g.stroke();
  }
  const u = rows.find((r) => Math.round(r[0] / w) === cur);
  const fmt = (t) => String(+t.toFixed(3));
  g.fillStyle = '#dde3ea';
  // and the bus's own busiest sliding window (summary.json), once the run is over
  const peak = util && util.max_window_duty > 0 ? `, peak ${(util.max_window_duty * 100).toFixed(1)} %` : '';
  const text = u ? `${(u[1] * 100).toFixed(1)} % in [${fmt(cur * w)}, ${fmt((cur + 1) * w)}) s${peak}` : '';
  g.fillText(text, W - 8 - g.measureText(text).width, uy + utilH / 2);
  g.strokeStyle = '#fff';
  g.beginPath(); g.moveTo(X(state.time), 0); g.lineTo(X(state.time), H); g.stroke();
}

function busLegend() {
  $('bus-legend').innerHTML = ['delivered', 'nacked', 'lost', 'corrupted', 'duplicate', 'dropped_queue']
    .map((s) => `<span><i style="background:${STATUS_COLOURS[s]}"></i>${s}</span>`).join('');
}

// --- side panel --------------------------------------------------------------------------
function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

function showSummary() {
  const m = state.meta, s = state.summary;
  const rows = [['scenario', m.scenario], ['mode', m.mode + ', ' + m.hosting], ['duration', m.duration_s + ' s']];
  if (s) {
    rows.push(['complete', s.complete ? 'yes' : 'no' + (s.incomplete_reason ? ': ' + s.incomplete_reason : '')]);
    rows.push(['verdict', s.passed ? 'passed' : 'failed']);
    if (typeof s.distance_m === 'number') rows.push(['distance', s.distance_m.toFixed(3) + ' m']);
    if (typeof s.heading_change_deg === 'number') rows.push(['heading', s.heading_change_deg.toFixed(1) + '°']);
    if (s.duty_factor) rows.push(['duty factor', Object.entries(s.duty_factor).map(([l, v]) => l + ' ' + (v === null ? '–' : v.toFixed(2))).join(' ')]);
    if (s.bus && typeof s.bus.utilization === 'number') rows.push(['bus', (s.bus.utilization * 100).toFixed(2) + ' %, ' + s.bus.frames + ' frames']);
    if (typeof s.real_time_factor === 'number') rows.push(['real time', s.real_time_factor.toFixed(2) + '×']);
  } else {
    rows.push(['summary', m.live ? 'when the run ends' : 'none (summary.json missing)']);
  }
  $('summary').innerHTML = '<table>' + rows.map(([k, v]) => `<tr><td>${escapeHtml(k)}</td><td>${escapeHtml(v)}</td></tr>`).join('') + '</table>';
  $('checks').innerHTML = s && s.checks ? s.checks.map((c) =>
    `<li class="${c.passed ? 'pass' : 'fail'}" title="${escapeHtml(c.detail || '')}">${escapeHtml(c.name)}: ${escapeHtml(c.detail || '')}</li>`).join('') : '';
  const faults = s && s.faults ? s.faults : m.faults;
  $('faults').innerHTML = faults.length ? faults.map((f) => {
    const rec = f.recognised_t === undefined ? '' : (f.recognised_t === null ? ', not recognised' : `, recognised at ${Number(f.recognised_t).toFixed(2)} s`);
    return `<li>t=${escapeHtml(f.t)} s ${escapeHtml(f.text || (f.action + ' ' + f.target))}${rec}</li>`;
  }).join('') : '<li>none</li>';
  const state_ = $('run-state');
  if (m.live && !state.finished) { state_.textContent = 'live'; state_.className = 'badge live'; }
  else if (s) { state_.textContent = s.passed ? 'passed' : 'failed'; state_.className = 'badge ' + (s.passed ? 'ok' : 'bad'); }
  else { state_.textContent = 'replay'; state_.className = 'badge'; }
}

function showReadout(k) {
  if (!hasRow(k)) { $('readout').textContent = `t = ${(k * state.dt).toFixed(3)} s (loading)`; return; }
  const deg = (v) => (v * 180 / Math.PI).toFixed(2);
  const active = [];
  for (const host of state.meta.legs.concat(['body'])) {
    const bits = val(k, host + '_behaviours');
    if (!bits) continue;
    state.meta.behaviours.forEach((b, i) => { if (bits & (1 << i)) active.push(host + ':' + b); });
  }
  const mask = val(k, 'present_mask');
  const absent = isNaN(mask) ? [] : state.meta.nodes.filter((n, i) => !(mask & (1 << i)));
  $('readout').textContent =
    `tick ${k}  t = ${(k * state.dt).toFixed(3)} s\n` +
    `x ${val(k, 'x').toFixed(3)}  y ${val(k, 'y').toFixed(3)}  z ${val(k, 'z').toFixed(3)} m\n` +
    `roll ${deg(val(k, 'roll'))}  pitch ${deg(val(k, 'pitch'))}  yaw ${deg(val(k, 'yaw'))}°\n` +
    `M ${val(k, 'M')}  spine ${deg(val(k, 'spine'))}°` + (absent.length ? `  absent: ${absent.join(' ')}` : '') + '\n' +
    (active.length ? 'active: ' + active.join(' ') : 'no behaviour active');
}

// --- controls (a live run only) -------------------------------------------------------------
function initControls() {
  const live = state.meta.live && !state.finished;
  const drivable = live && state.meta.control;
  const panel = $('controls');
  panel.classList.toggle('disabled', !drivable);
  for (const el of panel.querySelectorAll('button, input')) el.disabled = !drivable;
  $('control-state').textContent = drivable ? 'sends to the running cluster'
    : (live ? 'this run takes no control requests' : 'replay: nothing to drive');
  const send = async (line) => {
    try {
      await api('/api/control', { method: 'POST', body: line + '\n', headers: { 'Content-Type': 'text/plain' } });
      $('control-state').textContent = 'sent ' + line;
    } catch (e) {
      $('control-state').textContent = 'refused: ' + e.message;
    }
  };
  for (const b of panel.querySelectorAll('button[data-send]')) b.onclick = () => send(b.dataset.send);
  $('turn').oninput = () => { $('turn-value').textContent = $('turn').value; };
  $('turn').onchange = () => send('turn=' + $('turn').value);
}

// --- timeline ---------------------------------------------------------------------------------
function seekTick(k) {
  state.tick = Math.max(0, Math.min(Math.max(0, state.ticks - 1), Math.round(k)));
  state.time = state.tick * state.dt;
  state.followLive = state.tick >= state.ticks - 1;
  if (state.ticks > KEEP_ALL_TICKS) ensureAround(state.tick);
}

function setPlaying(p) {
  state.playing = p;
  $('play').textContent = p ? '⏸' : '▶';
}

function initTimeline() {
  $('play').onclick = () => setPlaying(!state.playing);
  $('step-back').onclick = () => { setPlaying(false); seekTick(state.tick - 1); };
  $('step-fwd').onclick = () => { setPlaying(false); seekTick(state.tick + 1); };
  $('speed').onchange = () => { state.speed = parseFloat($('speed').value); };
  $('scrub').oninput = () => seekTick(parseInt($('scrub').value, 10));
  const clickSeek = (id, toTime) => {
    $(id).addEventListener('mousedown', (e) => {
      const r = $(id).getBoundingClientRect();
      const t = toTime((e.clientX - r.left) * ($(id).width / r.width));
      if (t !== null) seekTick(t / state.dt);
    });
  };
  $('gait').addEventListener('mousemove', (e) => {
    const r = $('gait').getBoundingClientRect();
    const [t0, t1] = gaitWindow();
    const x = (e.clientX - r.left) * ($('gait').width / r.width);
    const t = t0 + (x - 46) / ($('gait').width - 50) * (t1 - t0);
    const near = state.events.filter((ev) => Math.abs(ev.t - t) < (t1 - t0) / 200);
    $('gait').title = near.map((ev) => `${ev.t.toFixed(2)} s ${ev.host}: ${ev.name}`).join('\n');
  });
  clickSeek('gait', (x) => { const [t0, t1] = gaitWindow(); const W = $('gait').width; return x < 46 ? null : t0 + (x - 46) / (W - 50) * (t1 - t0); });
  clickSeek('bus', (x) => { const w = parseFloat($('bus-window').value); const W = $('bus').width; return x < 46 ? null : state.time - w / 2 + (x - 46) / (W - 50) * w; });
  document.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'INPUT' && e.target.type !== 'range') return;
    const speeds = [0.25, 0.5, 1, 2, 4, 8];
    const si = speeds.indexOf(state.speed);
    if (e.key === ' ') { setPlaying(!state.playing); e.preventDefault(); }
    else if (e.key === 'ArrowRight') { setPlaying(false); seekTick(state.tick + (e.shiftKey ? Math.round(1 / state.dt) : 1)); e.preventDefault(); }
    else if (e.key === 'ArrowLeft') { setPlaying(false); seekTick(state.tick - (e.shiftKey ? Math.round(1 / state.dt) : 1)); e.preventDefault(); }
    else if (e.key === '[' && si > 0) { state.speed = speeds[si - 1]; $('speed').value = String(state.speed); }
    else if (e.key === ']' && si < speeds.length - 1) { state.speed = speeds[si + 1]; $('speed').value = String(state.speed); }
    else if (e.key === 'Home') seekTick(0);
    else if (e.key === 'End') seekTick(state.ticks - 1);
    else if (e.key === 'c') state.follow = !state.follow;
  });
}

let lastFrame = null;
function frame(now) {
  const wall = lastFrame === null ? 0 : Math.min(0.25, (now - lastFrame) / 1000);
  lastFrame = now;
  if (state.playing) {
    state.time += wall * state.speed;
    const end = Math.max(0, state.ticks - 1) * state.dt;
    if (state.time >= end) {
      state.time = end;
      if (!state.meta.live || state.finished) setPlaying(false);
    }
    state.tick = Math.round(state.time / state.dt);
    if (state.ticks > KEEP_ALL_TICKS) ensureAround(state.tick);
  } else if (state.meta.live && state.followLive && !state.finished) {
    seekTick(state.ticks - 1);
  }
  draw();
  requestAnimationFrame(frame);
}

function draw() {
  const k = state.tick;
  updateRobot(k);
  if (state.ticks <= KEEP_ALL_TICKS) updateTrail();
  render();
  drawGait();
  drawBus();
  showReadout(k);
  $('scrub').max = String(Math.max(0, state.ticks - 1));
  $('scrub').value = String(k);
  $('clock').textContent = `t = ${(k * state.dt).toFixed(3)} / ${(Math.max(0, state.ticks - 1) * state.dt).toFixed(2)} s`;
}

// --- live: rows and frames pushed by the server --------------------------------------------------
function startStream() {
  const es = new EventSource(`/api/stream?token=${encodeURIComponent(token)}&tick=${state.ticks}&frame=0`);
  es.addEventListener('rows', (e) => {
    const r = JSON.parse(e.data);
    state.ticks = Math.max(state.ticks, r.to);
    storeRows(r.from, r.rows);
    document.body.dataset.ticks = String(state.ticks);
    $('load-state').textContent = `${state.ticks} ticks`;
  });
  es.addEventListener('frames', () => { /* the bus lanes re-read their current seconds */ });
  es.addEventListener('status', (e) => {
    const s = JSON.parse(e.data);
    if (s.finished && !state.finished) { finish(); return; }
    // at most once a second: the utilisation bar and the markers (drive commands) so far
    const now = Date.now();
    if (state.liveRefreshing || now - (state.liveRefreshed || 0) < 1000) return;
    state.liveRefreshing = true;
    Promise.all([api('/api/utilization'), api('/api/meta')]).then(([u, m]) => {
      state.utilization = u;
      state.meta.commands = m.commands;
      state.meta.faults = m.faults;
    }).catch(countError).finally(() => { state.liveRefreshing = false; state.liveRefreshed = Date.now(); });
  });
  es.addEventListener('end', () => { es.close(); if (!state.finished) finish(); });
  es.onerror = () => { if (!state.finished) $('load-state').textContent = 'stream: reconnecting'; };
}

async function finish() {
  state.finished = true;
  state.busCache.clear();
  try {
    state.summary = await api('/api/summary');
    state.utilization = await api('/api/utilization');
    const m = await api('/api/meta');
    state.meta.commands = m.commands;
    state.meta.faults = m.faults;
  } catch (e) { countError(e); }
  document.body.dataset.utilizationWindows = String(state.utilization ? state.utilization.rows.length : 0);
  showSummary();
  initControls();
  $('load-state').textContent = `${state.ticks} ticks`;
}

// --- start ---------------------------------------------------------------------------------------
async function main() {
  initScene();
  busLegend();
  let meta = await api('/api/meta');
  // a live run opened before physics wrote telemetry.csv's header: wait for the columns
  while (meta.live && !meta.finished && meta.columns.length === 0) {
    $('load-state').textContent = 'waiting for the run to start';
    await new Promise((resolve) => setTimeout(resolve, 300));
    meta = await api('/api/meta');
  }
  state.meta = meta;
  state.dt = meta.dt;
  state.ticks = meta.ticks;
  state.ncols = meta.columns.length;
  meta.columns.forEach((c, i) => { state.col[c] = i; });
  state.finished = !meta.live || meta.finished;
  $('run-name').textContent = meta.scenario;
  $('run-mode').textContent = meta.mode + ' · ' + meta.hosting + (meta.live ? ' · live' : '');
  document.title = 'Hannibal · ' + meta.scenario;
  buildRobot(meta.robot);
  const [terrain, summary, utilization] = await Promise.all([api('/api/terrain'), api('/api/summary'), api('/api/utilization')]);
  buildTerrain(terrain);
  state.summary = summary;
  state.utilization = utilization;
  showSummary();
  initControls();
  initTimeline();
  // every row of a run up to KEEP_ALL_TICKS, in order; the first chunk first, to draw at once
  const total = Math.min(state.ticks, KEEP_ALL_TICKS);
  for (let c = 0; c * CHUNK < total; c++) {
    await loadChunk(c);
    $('load-state').textContent = `loaded ${Math.min(total, (c + 1) * CHUNK)} / ${state.ticks} ticks`;
    if (c === 0) { seekTick(0); draw(); }
  }
  if (state.ticks > KEEP_ALL_TICKS) ensureAround(0);
  // ?t=<s> opens the replay at that time (the README's screenshot)
  const startT = parseFloat(new URLSearchParams(location.search).get('t'));
  seekTick(meta.live && !state.finished ? state.ticks - 1 : (isNaN(startT) ? 0 : startT / state.dt));
  draw();
  document.body.dataset.ticks = String(state.ticks);
  document.body.dataset.canvasVariance = canvasVariance().toFixed(1);
  document.body.dataset.behaviourEvents = String(state.events.length);
  document.body.dataset.utilizationWindows = String(state.utilization ? state.utilization.rows.length : 0);
  document.body.dataset.loaded = '1';
  $('load-state').textContent = `${state.ticks} ticks`;
  if (meta.live && !state.finished) startStream();
  if (!meta.live) setPlaying(new URLSearchParams(location.search).get('play') === '1');
  requestAnimationFrame(frame);
}

main().catch((e) => { countError(e); $('load-state').textContent = 'error: ' + e.message; });
