// The 3D view of the operator page: the boom(s), the face, the tunnel contour and the holes.
// three.js is vendored (./three/README.md) and loaded only when the 3D tab is first opened.
// Geometry: GET /api/v1/boom/geometry once (each boom's joint chain and primitive shapes, as
// the URDF export writes them); joint values: the status snapshot (q_measured and
// travel_measured_m; a status with a list "booms" gives boom i's in booms[i]). The forward
// kinematics below runs in plain JavaScript doubles (three.js matrices are float32): each joint
// child = parent · Trans(xyz) · (Rot(axis, q) | Trans(axis · q)), the URDF joint convention.
"use strict";

const API = "/api/v1";
const BG = 0xfbfbfb;
const GREYS = { carrier: 0x8c8c8c, joint: 0x3a3a3a, boom: 0x6e6e6e, feed: 0xa6a6a6, drill: 0x262626, rod: 0xc8c8c8 };
const HOLE_COLORS = { planned: 0x9a9a9a, positioning: 0x8fb8ff, drilling: 0x2f6fd6, drilled: 0x3a3a3a, skipped: 0xff7a00 };
const SEL = 0x0047b3;

const S = window.jumboctlHMI.state;
const V = {
  shown: false, loading: null, three: null, geom: null, error: null, renderer: null, scene: null,
  camera: null, controls: null, booms: [], body: null, planGroup: null, planRef: null, holeMats: new Map(),
  dirty: true, rendered: 0, status: null, raf: 0,
};

// ---------------------------------------------------------------- kinematics (doubles)
function mul(A, B) {
  const C = [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]];
  for (let i = 0; i < 4; i++) for (let k = 0; k < 4; k++) {
    let s = 0;
    for (let j = 0; j < 4; j++) s += A[i][j] * B[j][k];
    C[i][k] = s;
  }
  return C;
}
function translation(v) { return [[1, 0, 0, v[0]], [0, 1, 0, v[1]], [0, 0, 1, v[2]], [0, 0, 0, 1]]; }
function rotation(a, t) {   // Rodrigues: rotation by t about the unit axis a
  const [x, y, z] = a, c = Math.cos(t), s = Math.sin(t), C = 1 - c;
  return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s, 0],
    [y * x * C + z * s, c + y * y * C, y * z * C - x * s, 0],
    [z * x * C - y * s, z * y * C + x * s, c + z * z * C, 0], [0, 0, 0, 1]];
}

// Every link's transform in the view frame for joint values vals (rad | m, in chain order).
function linkFrames(g, vals) {
  const T = { base: g.base_T };
  g.joints.forEach((j, i) => {
    const v = Number.isFinite(vals[i]) ? vals[i] : 0;
    const m = j.type === "revolute" ? rotation(j.axis, v) : translation(j.axis.map((c) => c * v));
    T[j.child] = mul(mul(T[j.parent], translation(j.xyz)), m);
  });
  return T;
}

function jointValues(d, i) {
  const b = Array.isArray(d && d.booms) ? d.booms[i] : (i === 0 ? d : null);
  if (!b || !Array.isArray(b.q_measured)) return null;
  return b.q_measured.concat([Number.isFinite(b.travel_measured_m) ? Math.max(0, b.travel_measured_m) : 0]);
}

// The bit tip (the drill link's origin) of boom i for q (7) and the drill travel, view frame.
function fk(i, q, travel) {
  const g = V.geom && V.geom.booms[i];
  if (!g) return null;
  const T = linkFrames(g, q.concat([travel || 0]));
  const tip = T.drill || T.feed;
  return [tip[0][3], tip[1][3], tip[2][3]];
}

// ---------------------------------------------------------------- scene
async function loadGeometry() {
  const headers = { Accept: "application/json" };
  if (S.token) headers.Authorization = "Bearer " + S.token;
  const r = await fetch(API + "/boom/geometry", { headers, cache: "no-store", credentials: "omit" });
  if (!r.ok) throw new Error("boom geometry: HTTP " + r.status);
  return r.json();
}

async function init() {
  const [three, controls, geom] = await Promise.all([
    import("./three/three.module.js"), import("./three/OrbitControls.js"), loadGeometry(),
  ]);
  const THREE = three;
  V.three = THREE;
  V.geom = geom;
  const canvas = document.getElementById("view3d");
  try {
    V.renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
  } catch (e) {
    throw new Error("the 3D view needs WebGL (" + e.message + ")");
  }
  V.renderer.setPixelRatio(window.devicePixelRatio || 1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BG);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x808080, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(-4, 6, 10);
  scene.add(sun);
  const cam = new THREE.PerspectiveCamera(45, 1.5, 0.1, 300);
  cam.up.set(0, 0, 1);   // z up, as the rig's frames
  cam.position.set(-2.5, -8.0, 5.0);   // behind the rig, on its right, above
  V.camera = cam;
  V.controls = new controls.OrbitControls(cam, canvas);
  V.controls.target.set(6.0, 0, 0.0);
  V.controls.update();
  V.controls.addEventListener("change", () => { V.dirty = true; });
  const car = geom.carrier || null;   // a carrier runtime: its floor and body, boom 0's frame
  const floorZ = car && Number.isFinite(car.floor_z_m) ? car.floor_z_m : -(geom.booms[0] ? geom.booms[0].pivot_height_m : 0);
  const grid = new THREE.GridHelper(30, 30, 0xb0b0b0, 0xdddddd);
  grid.rotation.x = Math.PI / 2;   // the helper lies in x-z: turned onto the floor (x-y)
  grid.position.set(6, 0, floorZ);
  scene.add(grid);
  for (const g of geom.booms) V.booms.push(buildBoom(THREE, scene, g));
  if (car && car.body) {   // the carrier body: a box posed by its 4x4 in the view frame
    const b = car.body;
    const mesh = new THREE.Mesh(new THREE.BoxGeometry(b.size_m[0], b.size_m[1], b.size_m[2]),
      new THREE.MeshStandardMaterial({ color: GREYS.carrier, roughness: 0.8, metalness: 0.05 }));
    mesh.matrixAutoUpdate = false;
    setMatrix(THREE, mesh, b.T);
    scene.add(mesh);
    V.body = mesh;
  }
  V.scene = scene;
  resize();
  new ResizeObserver(resize).observe(canvas.parentElement);
}

function buildBoom(THREE, scene, g) {
  const links = {};
  const root = new THREE.Group();
  for (const name of ["base", ...g.joints.map((j) => j.child)]) {
    const grp = new THREE.Group();
    grp.matrixAutoUpdate = false;
    root.add(grp);
    links[name] = grp;
  }
  for (const s of g.shapes) {
    let geo;
    if (s.kind === "box") geo = new THREE.BoxGeometry(s.size[0], s.size[1], s.size[2]);
    else {
      geo = new THREE.CylinderGeometry(s.size[1] / 2, s.size[1] / 2, s.size[0], 20);
      geo.rotateZ(-Math.PI / 2);   // three's cylinder lies along y; ours along x
    }
    geo.translate(s.center[0], s.center[1], s.center[2]);
    const mat = new THREE.MeshStandardMaterial({ color: GREYS[s.material] ?? 0x777777, roughness: 0.7, metalness: 0.1 });
    if (links[s.link]) links[s.link].add(new THREE.Mesh(geo, mat));
  }
  scene.add(root);
  return { g, links };
}

function setMatrix(THREE, obj, T) {
  obj.matrix.set(T[0][0], T[0][1], T[0][2], T[0][3], T[1][0], T[1][1], T[1][2], T[1][3],
    T[2][0], T[2][1], T[2][2], T[2][3], 0, 0, 0, 1);
  obj.matrixWorldNeedsUpdate = true;
}

// The face (contour, a translucent plane), the tunnel behind it and the holes (collar -> toe).
function buildPlan(THREE, plan) {
  if (V.planGroup) { V.scene.remove(V.planGroup); V.planGroup = null; }
  V.holeMats = new Map();
  V.planRef = plan;
  if (!plan || !Array.isArray(plan.holes)) return;
  const grp = new THREE.Group();
  const m = S.faceMap && S.faceMap.toBase;
  const fx = plan.face_x_base_m;
  const prof = plan.profile_face_m || [];
  if (m && prof.length >= 3 && Number.isFinite(fx)) {
    const yz = prof.map((p) => window.applyAffine(m, p));
    const ring = (x) => new THREE.BufferGeometry().setFromPoints(yz.map(([y, z]) => new THREE.Vector3(x, y, z)));
    const edge = new THREE.LineBasicMaterial({ color: 0x6b4f2a });
    grp.add(new THREE.LineLoop(ring(fx), edge));
    const far = fx - 14;
    grp.add(new THREE.LineLoop(ring(far), new THREE.LineBasicMaterial({ color: 0xb8b8b8 })));
    const pts = [];
    for (let k = 0; k < yz.length; k += Math.max(1, Math.floor(yz.length / 12))) {
      pts.push(new THREE.Vector3(fx, yz[k][0], yz[k][1]), new THREE.Vector3(far, yz[k][0], yz[k][1]));
    }
    grp.add(new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({ color: 0xc8c8c8 })));
    const shape = new THREE.Shape(yz.map(([y, z]) => new THREE.Vector2(y, z)));
    const face = new THREE.Mesh(new THREE.ShapeGeometry(shape),
      new THREE.MeshBasicMaterial({ color: 0xc9b48f, transparent: true, opacity: 0.35, side: THREE.DoubleSide, depthWrite: false }));
    face.matrixAutoUpdate = false;   // shape (u, v) -> (fx, u, v): the face plane
    face.matrix.set(0, 0, 1, fx - 0.01, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1);
    grp.add(face);
  }
  const dotGeo = new THREE.SphereGeometry(0.07, 10, 8);
  for (const h of plan.holes) {
    const c = h.collar_base_m, t = h.toe_base_m;
    if (!c || !t) continue;
    const mat = new THREE.LineBasicMaterial({ color: HOLE_COLORS.planned });
    const dmat = new THREE.MeshBasicMaterial({ color: HOLE_COLORS.planned });
    grp.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(...c), new THREE.Vector3(...t)]), mat));
    const dot = new THREE.Mesh(dotGeo, dmat);
    dot.position.set(c[0], c[1], c[2]);
    grp.add(dot);
    V.holeMats.set(h.hole_id, [mat, dmat]);
  }
  V.scene.add(grp);
  V.planGroup = grp;
}

function apply(d) {
  if (!V.scene || !d) return;
  const THREE = V.three;
  V.booms.forEach((b, i) => {
    const vals = jointValues(d, i);
    if (!vals) return;
    const T = linkFrames(b.g, vals);
    for (const [name, grp] of Object.entries(b.links)) if (T[name]) setMatrix(THREE, grp, T[name]);
  });
  if (S.plan !== V.planRef) buildPlan(THREE, S.plan);
  const states = (d.round && d.round.holes) || {};
  for (const [id, mats] of V.holeMats) {
    const c = id === d.selected_hole ? SEL : HOLE_COLORS[states[id] || "planned"] ?? HOLE_COLORS.planned;
    for (const m of mats) m.color.setHex(c);
  }
  V.dirty = true;
}

function resize() {
  if (!V.renderer) return;
  const box = V.renderer.domElement.parentElement;
  const w = Math.max(1, box.clientWidth), h = Math.max(1, box.clientHeight);
  V.renderer.setSize(w, h, false);
  V.camera.aspect = w / h;
  V.camera.updateProjectionMatrix();
  V.dirty = true;
}

function frame() {
  V.raf = 0;
  if (!V.shown) return;
  if (V.dirty && V.renderer) {
    V.dirty = false;
    V.renderer.render(V.scene, V.camera);
    V.rendered += 1;
  }
  V.raf = requestAnimationFrame(frame);
}

function showMessage(text) {
  const el = document.getElementById("view3d-msg");
  el.textContent = text;
  el.hidden = !text;
}

// ---------------------------------------------------------------- hooks (app.js calls these)
function show(on) {
  V.shown = on;
  if (!on) return;
  if (!V.loading) {
    showMessage("loading the 3D view…");
    V.loading = init().then(() => { showMessage(""); apply(V.status || S.status); }).catch((e) => {
      V.error = String(e.message || e);
      showMessage(V.error);
      V.loading = null;   // opening the tab again tries again
    });
  }
  resize();
  if (!V.raf) V.raf = requestAnimationFrame(frame);
}

function update(d) {
  V.status = d;
  if (V.shown) apply(d);
}

// Rendered pixels unlike the background (a fresh render, read back at once), for the tests.
function drawnPixels() {
  if (!V.renderer) return 0;
  V.renderer.render(V.scene, V.camera);
  const gl = V.renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let n = 0;
  for (let k = 0; k < px.length; k += 4) if (Math.abs(px[k] - 0xfb) + Math.abs(px[k + 1] - 0xfb) + Math.abs(px[k + 2] - 0xfb) > 24) n += 1;
  return n;
}

// The drill tip of boom 0 from the newest snapshot: this page's kinematics and the server's.
function checkTip() {
  const d = S.status, vals = jointValues(d, 0);
  if (!vals || !d.boom) return null;
  return { js: fk(0, vals.slice(0, 7), vals[7]), server: d.boom.bit_base_m };
}

// Every boom's bit tip as drawn now (the view frame), from the newest snapshot, for the tests.
function tips() {
  const d = V.status || S.status;
  return V.booms.map((b, i) => {
    const vals = jointValues(d, i);
    return vals ? fk(i, vals.slice(0, 7), vals[7]) : null;
  });
}

window.jumboctl3D = {
  show, update, fk, checkTip, drawnPixels,
  stats: () => ({ ready: !!V.scene, error: V.error, rendered: V.rendered, booms: V.booms.length, holes: V.holeMats.size, body: !!V.body }),
  tips,
};
if (S.tab === "3d") show(true);
