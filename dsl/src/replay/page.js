// The replay page of `brace view` (docs/view.md): draws the motions that brace computed
// (every frame's pose per sample, contact forces, the SUF); it computes no kinematics.
// World z is up. The URL fragment sets the view: #t=SECONDS|start|end (paused there),
// &hud=0 hides the text and controls, &motion=NAME shows one motion only.
import * as THREE from 'three';
import { OrbitControls } from 'three/orbit';

const data = JSON.parse(document.getElementById('replay-data').textContent);
const hash = new URLSearchParams(location.hash.slice(1));
const $ = (id) => document.getElementById(id);

// Colours per motion: the plan first, then simulated runs.
const PALETTE = [0xb8bcc4, 0x4f8fdc, 0x53b36b, 0xc77dd9];
const FORCE_COLOR = 0xd8402f;
const CONE_COLOR = 0x2fa56a;
const SUF_COLOR = 0xf0a020;
const TARGET_COLOR = 0xc0209a;
const Y = new THREE.Vector3(0, 1, 0);

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setSize(window.innerWidth, window.innerHeight);
$('view').appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf4f5f7);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(2, -3, 5);
scene.add(sun);

const camera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.01, 200);
camera.up.set(0, 0, 1);

// Ground grid (1 m squares, 10 cm lines) in the plane z = 0, and world axes.
const grid = new THREE.GridHelper(6, 60, 0x9aa0aa, 0xd6d9de);
grid.rotation.x = Math.PI / 2;
scene.add(grid);
const axes = new THREE.AxesHelper(0.3);
scene.add(axes);

const frameCount = data.frames.length;
const motions = data.motions.map((m, i) => buildMotion(m, i));
const tEnd = Math.max(...data.motions.map((m) => m.times[m.times.length - 1]));

// Labels: HTML placed at projected 3D points each frame.
const labels = [];
function label(text, cls, where) {
  const el = document.createElement('div');
  el.className = 'label ' + cls;
  el.textContent = text;
  $('labels').appendChild(el);
  labels.push({ el, where });
}
label('x', 'axis', () => new THREE.Vector3(0.33, 0, 0));
label('y', 'axis', () => new THREE.Vector3(0, 0.33, 0));
label('z', 'axis', () => new THREE.Vector3(0, 0, 0.33));
for (const t of data.targets) {
  const dot = new THREE.Mesh(
    new THREE.SphereGeometry(0.02, 16, 12),
    new THREE.MeshStandardMaterial({ color: TARGET_COLOR }),
  );
  dot.position.fromArray(t.position);
  scene.add(dot);
  const ring = new THREE.Mesh(
    new THREE.TorusGeometry(0.045, 0.004, 8, 32),
    new THREE.MeshBasicMaterial({ color: TARGET_COLOR }),
  );
  ring.position.fromArray(t.position);
  scene.add(ring);
  label(t.label, 'target', () => new THREE.Vector3().fromArray(t.position));
}
const first = motions[0];
// The contact surfaces: a patch through each contact point, normal to its cone's axis
// (the ground, slabs, a ramp, a ceiling), where the first motion has it at the start.
for (const [k, c] of data.contacts.entries()) {
  if (!c.normal) continue;
  const patch = new THREE.Mesh(new THREE.CircleGeometry(0.14, 40), new THREE.MeshBasicMaterial({
    color: 0x7d8796, transparent: true, opacity: 0.35, side: THREE.DoubleSide, depthWrite: false,
  }));
  patch.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), new THREE.Vector3().fromArray(c.normal).normalize());
  patch.position.copy(first.contactPoint(k));
  scene.add(patch);
}
for (const [k, c] of data.contacts.entries()) {
  label(c.name, 'contact', () => first.contactPoint(k));
}
if (data.disturbance) {
  label(`push at ${data.disturbance.name}`, 'suf', () => first.framePosition(data.disturbance.frame));
}

function shapeGeometry(s) {
  switch (s.type) {
    case 'box':
      return new THREE.BoxGeometry(s.size[0], s.size[1], s.size[2]);
    case 'sphere':
      return new THREE.SphereGeometry(s.radius, 20, 14);
    case 'cylinder':
      // three's cylinders run along y, URDF's along z.
      return new THREE.CylinderGeometry(s.radius, s.radius, s.length, 20).rotateX(Math.PI / 2);
    case 'capsule':
      return new THREE.CapsuleGeometry(s.radius, s.length, 6, 16).rotateX(Math.PI / 2);
    default:
      throw new Error(`unknown shape type ${s.type}`);
  }
}

// One robot per motion, with its force arrows, cones and SUF sphere.
function buildMotion(m, index) {
  const color = PALETTE[index % PALETTE.length];
  const ghost = index > 0;
  const material = new THREE.MeshStandardMaterial({
    color, roughness: 0.6, metalness: 0.1,
    transparent: ghost, opacity: ghost ? 0.55 : 1,
  });
  const root = new THREE.Group();
  scene.add(root);
  const links = data.frames.map((name, f) => {
    const g = new THREE.Group();
    g.name = name;
    for (const s of data.shapes[f]) {
      const mesh = new THREE.Mesh(shapeGeometry(s), material);
      mesh.position.fromArray(s.origin.p);
      mesh.quaternion.fromArray(s.origin.q);
      g.add(mesh);
    }
    root.add(g);
    return g;
  });
  // Bones: a rod from each body to its parent, so that links without shapes show.
  const rod = new THREE.CylinderGeometry(0.012, 0.012, 1, 10).translate(0, 0.5, 0);
  const boneMaterial = new THREE.MeshStandardMaterial({ color: 0x50555f, transparent: ghost, opacity: ghost ? 0.55 : 1 });
  const bones = data.bones.map(() => {
    const b = new THREE.Mesh(rod, boneMaterial);
    root.add(b);
    return b;
  });
  const arrows = data.contacts.map(() => {
    const a = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.1, FORCE_COLOR, 0.05, 0.03);
    root.add(a);
    return a;
  });
  const cones = data.contacts.map((c) => {
    if (!c.normal) return null;
    const h = 0.12;
    const geometry = new THREE.ConeGeometry(c.mu * h, h, 32, 1, true).rotateX(Math.PI).translate(0, h / 2, 0);
    const cone = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({
      color: CONE_COLOR, transparent: true, opacity: 0.28, side: THREE.DoubleSide, depthWrite: false,
    }));
    cone.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), new THREE.Vector3().fromArray(c.normal).normalize());
    root.add(cone);
    return cone;
  });
  let sphere = null;
  if (data.disturbance && m.suf) {
    sphere = new THREE.Mesh(new THREE.SphereGeometry(1, 32, 20), new THREE.MeshStandardMaterial({
      color: SUF_COLOR, transparent: true, opacity: 0.35, depthWrite: false,
    }));
    root.add(sphere);
  }

  const pose = new Float64Array(7 * frameCount);
  let sample = 0;
  const qa = new THREE.Quaternion();
  const qb = new THREE.Quaternion();
  const state = {
    name: m.name, root, color, sample: 0, force: [], suf: null,
    framePosition(f) {
      return new THREE.Vector3(pose[7 * f], pose[7 * f + 1], pose[7 * f + 2]);
    },
    contactPoint(k) {
      return this.framePosition(data.contacts[k].frame);
    },
    // Poses at time t: linear in position, slerp in rotation between samples.
    set(t) {
      const ts = m.times;
      t = Math.min(Math.max(t, 0), ts[ts.length - 1]);
      while (sample > 0 && ts[sample] > t) sample--;
      while (sample < ts.length - 2 && ts[sample + 1] <= t) sample++;
      const j = Math.min(sample + 1, ts.length - 1);
      const s = j === sample ? 0 : Math.min(1, (t - ts[sample]) / (ts[j] - ts[sample]));
      const a = m.poses[sample];
      const b = m.poses[j];
      for (let f = 0; f < frameCount; f++) {
        const o = 7 * f;
        for (let i = 0; i < 3; i++) pose[o + i] = a[o + i] + s * (b[o + i] - a[o + i]);
        qa.set(a[o + 3], a[o + 4], a[o + 5], a[o + 6]);
        qb.set(b[o + 3], b[o + 4], b[o + 5], b[o + 6]);
        qa.slerp(qb, s);
        pose[o + 3] = qa.x; pose[o + 4] = qa.y; pose[o + 5] = qa.z; pose[o + 6] = qa.w;
        links[f].position.set(pose[o], pose[o + 1], pose[o + 2]);
        links[f].quaternion.set(qa.x, qa.y, qa.z, qa.w);
      }
      data.bones.forEach(([p, c], i) => {
        const from = this.framePosition(p);
        const along = this.framePosition(c).sub(from);
        const length = along.length();
        bones[i].visible = length > 1e-6;
        if (length > 1e-6) {
          bones[i].position.copy(from);
          bones[i].quaternion.setFromUnitVectors(Y, along.divideScalar(length));
          bones[i].scale.set(1, length, 1);
        }
      });
      // Forces and the SUF are held on each sample interval (piecewise constant plans).
      const held = s >= 1 ? j : sample;
      this.force = m.forces ? m.forces[held] : [];
      data.contacts.forEach((c, k) => {
        const at = this.contactPoint(k);
        if (cones[k]) cones[k].position.copy(at);
        const f = m.forces ? new THREE.Vector3().fromArray(m.forces[held][k]) : null;
        const n = f ? f.length() : 0;
        arrows[k].visible = n > 1e-9;
        if (n > 1e-9) {
          arrows[k].position.copy(at);
          arrows[k].setDirection(f.clone().divideScalar(n));
          const len = n / data.force_scale;
          arrows[k].setLength(len, Math.min(0.05, 0.4 * len), Math.min(0.03, 0.25 * len));
        }
      });
      this.suf = m.suf ? m.suf[held] : null;
      if (sphere) {
        const r = Math.max(this.suf, 0) / data.force_scale;
        sphere.visible = r > 1e-9;
        sphere.scale.setScalar(Math.max(r, 1e-6));
        sphere.position.copy(this.framePosition(data.disturbance.frame));
      }
    },
  };
  state.set(0);
  return state;
}

// The camera looks at the first motion's robot from the front left, far enough to see it.
function frameCamera() {
  const box = new THREE.Box3();
  const m = data.motions[0];
  for (const p of [m.poses[0], m.poses[m.poses.length - 1]]) {
    for (let f = 0; f < frameCount; f++) box.expandByPoint(new THREE.Vector3(p[7 * f], p[7 * f + 1], p[7 * f + 2]));
  }
  for (const t of data.targets) box.expandByPoint(new THREE.Vector3().fromArray(t.position));
  box.expandByPoint(new THREE.Vector3(box.min.x, box.min.y, 0));
  const center = box.getCenter(new THREE.Vector3());
  const size = Math.max(box.getSize(new THREE.Vector3()).length(), 0.5);
  camera.position.copy(center).add(new THREE.Vector3(1.1, -1.5, 0.8).normalize().multiplyScalar(1.3 * size));
  camera.lookAt(center);
  return center;
}
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(frameCamera());
controls.update();

// The heads-up display: time, slider, play/pause, motions, SUF bar, legend.
const slider = $('slider');
slider.max = String(tEnd);
slider.step = String(tEnd / 1000);
// Names come from the data (a model's choices, --name): text, never markup.
const escape = (text) => text.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');
const sufMax = Math.max(0, ...data.motions.flatMap((m) => m.suf || []));
function describe() {
  $('time').textContent = `t = ${time.toFixed(3)} s of ${tEnd.toFixed(3)} s`;
  const lines = motions.map((m) => {
    const swatch = `<span class="swatch" style="background:#${m.color.toString(16).padStart(6, '0')}"></span>`;
    const forces = m.force.map((f, k) => `${data.contacts[k].name} ${Math.hypot(...f).toFixed(0)} N`);
    const suf = m.suf === null ? '' :
      `<br>SUF ${m.suf.toFixed(1)} N <span class="suf-track"><span class="suf-bar" style="width:${
        sufMax > 0 ? (100 * Math.max(m.suf, 0)) / sufMax : 0}%"></span></span>`;
    return `<div>${swatch}${escape(m.name)}${suf}` +
      (forces.length ? `<br><small>${escape(forces.join(' · '))}</small>` : '') + '</div>';
  });
  $('motions').innerHTML = lines.join('');
}
$('scale').textContent = `arrows and SUF sphere: 1 m = ${data.force_scale} N`;
$('title').textContent = data.title;

function placeLabels() {
  const w = window.innerWidth;
  const h = window.innerHeight;
  for (const { el, where } of labels) {
    const p = where().project(camera);
    el.hidden = p.z > 1;
    el.style.transform = `translate(${((p.x + 1) / 2) * w}px, ${((1 - p.y) / 2) * h}px)`;
  }
}

let time = 0;
let playing = false;
let last = null;
function show(t) {
  time = Math.min(Math.max(t, 0), tEnd);
  for (const m of motions) m.set(time);
  slider.value = String(time);
  describe();
  render();
}
function render() {
  renderer.render(scene, camera);
  placeLabels();
}
function frame(now) {
  if (!playing) return;
  if (last !== null) {
    let t = time + ((now - last) / 1000) * Number($('speed').value);
    if (t > tEnd) t = 0;
    show(t);
  }
  last = now;
  requestAnimationFrame(frame);
}
function play(on) {
  playing = on;
  last = null;
  $('play').textContent = on ? 'pause' : 'play';
  if (on) requestAnimationFrame(frame);
}
$('play').addEventListener('click', () => play(!playing));
slider.addEventListener('input', () => {
  play(false);
  show(Number(slider.value));
});
controls.addEventListener('change', render);
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  render();
});

const only = hash.get('motion');
if (only !== null) {
  if (!motions.some((m) => m.name === only)) throw new Error(`#motion=${only}: no motion of that name`);
  for (const m of motions) m.root.visible = m.name === only;
}
if (hash.get('hud') === '0') $('hud').hidden = true;
const at = hash.get('t');
if (at === null) {
  show(0);
  play(true);
} else {
  const t = at === 'end' ? tEnd : at === 'start' ? 0 : Number(at);
  if (!Number.isFinite(t)) throw new Error(`#t=${at}: not a time`);
  show(t);
}
if (document.body.dataset.status !== 'error') document.body.dataset.status = 'ready';
