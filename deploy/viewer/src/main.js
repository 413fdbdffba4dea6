// The replay page: a run folder in 3-D (map, Q, drones with trails and safety spheres, their
// regions with the shared faces, trajectories and goals, the capture moment), a timeline and
// the referee's plots linked to it. deploy/view.sh packs a run into run-data.js beside the
// built page; opened without one, the page asks for a run folder.
//
// For tests and scripts, window.sprrViewer says when the run is loaded (ready, error, loadMs),
// what it shows (droneCount, time, captureTime) and how much of the canvas is drawn
// (pixelStats()).

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { Plot } from './plots.js';
import { HEALTH } from './replay.js';
import { isRunFile, parseRun } from './run.js';

const $ = (id) => document.getElementById(id);
const viewer = { ready: false, error: null, loadMs: null, droneCount: 0, time: 0,
  captureTime: null };
window.sprrViewer = viewer;

const EVADER_COLOUR = new THREE.Color('#ef5350');
const SHARED_COLOUR = new THREE.Color('#ffd54f');
const BACKGROUND = new THREE.Color('#10141a');

// Ten well-separated hues (none the evader's red), then the same hues lighter and darker.
const PURSUER_HUES = [0.58, 0.33, 0.08, 0.78, 0.5, 0.16, 0.67, 0.9, 0.25, 0.42];
function pursuerColour(i) {
  const round = Math.floor(i / PURSUER_HUES.length) % 3;
  return new THREE.Color().setHSL(PURSUER_HUES[i % PURSUER_HUES.length], 0.75,
    [0.6, 0.78, 0.45][round]);
}

// Height colours, blue low to red high.
function heightColour(a, out) {
  return out.setHSL(0.66 * (1 - Math.min(1, Math.max(0, a))), 0.8, 0.55);
}

function decodeBase64(s) {
  if (Uint8Array.fromBase64) return Uint8Array.fromBase64(s);
  const bin = atob(s);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

// A polytope's faces as one triangle soup (fans over each loop) and its edges.
function polytopeGeometry(poly, faceFilter = null) {
  const tris = [];
  const edges = [];
  const v = poly.vertices;
  poly.faces.forEach((face, f) => {
    if (faceFilter !== null && f !== faceFilter) return;
    const l = face.loop;
    for (let i = 1; i + 1 < l.length; ++i) tris.push(l[0], l[i], l[i + 1]);
    for (let i = 0; i < l.length; ++i) edges.push(l[i], l[(i + 1) % l.length]);
  });
  const pos = new THREE.BufferAttribute(v, 3);
  const surface = new THREE.BufferGeometry();
  surface.setAttribute('position', pos);
  surface.setIndex(tris);
  const outline = new THREE.BufferGeometry();
  outline.setAttribute('position', pos);
  outline.setIndex(edges);
  return { surface, outline };
}

// A translucent polytope that follows a drone's plans: rebuilt only when the plan changes.
class RegionView {
  constructor(scene, colour, opacity, edgeOpacity) {
    this.mesh = new THREE.Mesh(new THREE.BufferGeometry(), new THREE.MeshBasicMaterial({
      color: colour, transparent: true, opacity, side: THREE.DoubleSide, depthWrite: false }));
    this.edges = new THREE.LineSegments(new THREE.BufferGeometry(),
      new THREE.LineBasicMaterial({ color: colour, transparent: true, opacity: edgeOpacity }));
    scene.add(this.mesh, this.edges);
    this.key = null;
  }
  show(poly, key, faceFilter = null) {
    const visible = poly !== null && poly.faces.length > 0;
    this.mesh.visible = this.edges.visible = visible;
    if (!visible || key === this.key) return;
    this.key = key;
    const g = polytopeGeometry(poly, faceFilter);
    this.mesh.geometry.dispose();
    this.edges.geometry.dispose();
    this.mesh.geometry = g.surface;
    this.edges.geometry = g.outline;
  }
  hide() { this.mesh.visible = this.edges.visible = false; }
}

class DroneView {
  constructor(scene, drone, colour, rSafe) {
    this.drone = drone;
    this.colour = colour;
    this.body = new THREE.Group();
    const bodyMaterial = new THREE.MeshStandardMaterial({ color: colour, roughness: 0.5 });
    this.body.add(new THREE.Mesh(new THREE.SphereGeometry(0.12, 16, 12), bodyMaterial));
    for (const yaw of [Math.PI / 4, -Math.PI / 4]) {
      const arm = new THREE.Mesh(new THREE.BoxGeometry(0.5, 0.04, 0.03), bodyMaterial);
      arm.rotation.z = yaw;
      this.body.add(arm);
    }
    this.sphere = new THREE.Mesh(new THREE.SphereGeometry(rSafe, 24, 16),
      new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: 0.13,
        depthWrite: false }));
    const trailGeometry = new THREE.BufferGeometry();
    trailGeometry.setAttribute('position', new THREE.BufferAttribute(drone.states.p, 3));
    trailGeometry.setDrawRange(0, 0);
    this.trail = new THREE.Line(trailGeometry, new THREE.LineBasicMaterial({ color: colour }));
    this.path = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineDashedMaterial({
      color: colour, dashSize: 0.25, gapSize: 0.15 }));
    this.goal = new THREE.Mesh(new THREE.OctahedronGeometry(0.12),
      new THREE.MeshBasicMaterial({ color: colour, wireframe: true }));
    this.region = new RegionView(scene, colour, drone.role === 'evader' ? 0.16 : 0.07,
      drone.role === 'evader' ? 0.8 : 0.45);
    this.shared = new RegionView(scene, SHARED_COLOUR, 0.55, 1.0);
    this.planKey = null;
    scene.add(this.body, this.sphere, this.trail, this.path, this.goal);
  }
}

class Viewer {
  constructor(run) {
    this.run = run;
    this.time = run.tStart;
    this.playing = false;
    this.speed = 1;
    const stage = $('stage');
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(BACKGROUND);
    stage.prepend(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, -2, 3);
    this.scene.add(sun);

    const lo = new THREE.Vector3(...run.worldMin);
    const hi = new THREE.Vector3(...run.worldMax);
    const size = hi.clone().sub(lo);
    const centre = lo.clone().add(hi).multiplyScalar(0.5);
    this.addWorld(lo, hi, size, centre);
    this.addMap(lo, hi);

    // The whole of Q in view, from the south-west and above.
    const fov = 45;
    this.camera = new THREE.PerspectiveCamera(fov, 1, 0.05, 20 * size.length());
    this.camera.up.set(0, 0, 1);
    const fit = (0.5 * size.length()) / Math.sin((0.5 * fov * Math.PI) / 180);
    this.camera.position.copy(centre).add(new THREE.Vector3(-0.3, -0.8, 0.6).normalize()
      .multiplyScalar(0.72 * fit));
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.copy(centre);
    this.controls.update();
    this.home = { position: this.camera.position.clone(), target: centre.clone() };
    this.followOffset = new THREE.Vector3(-0.3, -0.8, 0.7).normalize().multiplyScalar(10);

    let pursuerIndex = 0;
    this.views = run.drones.map((d) => new DroneView(this.scene, d,
      d.role === 'evader' ? EVADER_COLOUR : pursuerColour(pursuerIndex++), run.rSafe));
    // The evader's region as one pursuer built it (each pursuer's record keeps its own view).
    this.evaderSeen = new RegionView(this.scene, EVADER_COLOUR, 0.16, 0.8);
    this.evaderView = 'own';
    for (const d of run.pursuers) {
      const option = document.createElement('option');
      option.value = String(d.id);
      option.textContent = `as drone ${d.id} sees it`;
      $('evader-view').append(option);
    }
    $('evader-view').addEventListener('change', () => {
      this.evaderView = $('evader-view').value;
      this.dirty = true;
    });
    this.captureMark = new THREE.Mesh(new THREE.SphereGeometry(run.rCapture, 32, 16),
      new THREE.MeshBasicMaterial({ color: SHARED_COLOUR, wireframe: true }));
    this.captureMark.visible = false;
    this.scene.add(this.captureMark);
    if (run.captureTime !== null && run.evader) {
      const at = run.positionAt(run.evader, run.captureTime);
      if (at) this.captureMark.position.set(...at);
    }
    this.layers = {};
    for (const id of ['show-map', 'show-regions', 'show-evader-region', 'show-shared',
      'show-paths', 'show-trails', 'show-spheres']) {
      this.layers[id] = $(id).checked;
      $(id).addEventListener('change', () => { this.layers[id] = $(id).checked; this.dirty = true; });
    }
    $('camera').addEventListener('change', () => this.setCamera($('camera').value));
    this.setUpHud();
    this.setUpTimeline();
    this.setUpPlots();
    window.addEventListener('resize', () => this.resize());
    this.resize();
    this.dirty = true;
  }

  addWorld(lo, hi, size, centre) {
    const box = new THREE.LineSegments(
      new THREE.EdgesGeometry(new THREE.BoxGeometry(size.x, size.y, size.z)),
      new THREE.LineBasicMaterial({ color: 0x8899aa }));
    box.position.copy(centre);
    this.scene.add(box);
    const grid = new THREE.GridHelper(Math.max(size.x, size.y), Math.round(Math.max(size.x,
      size.y)), 0x2c3440, 0x222831);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(centre.x, centre.y, lo.z);
    this.scene.add(grid);
  }

  addMap(lo, hi) {
    const m = this.run.map;
    const colours = new Float32Array(m.length);
    const c = new THREE.Color();
    for (let i = 0; i < m.length; i += 3) {
      heightColour((m[i + 2] - lo.z) / Math.max(1e-6, hi.z - lo.z), c);
      colours[i] = c.r; colours[i + 1] = c.g; colours[i + 2] = c.b;
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(m, 3));
    g.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    this.map = new THREE.Points(g, new THREE.PointsMaterial({ size: 0.09, vertexColors: true }));
    this.scene.add(this.map);
  }

  setUpHud() {
    const run = this.run;
    const folder = run.referee.folder ?? window.SPRR_RUN?.folder ?? 'run';
    $('title').textContent = `SPRR run: ${folder}`;
    const count = run.drones.length;
    $('drone-count').textContent =
      `${count} (${run.pursuers.length} pursuers, ${run.evader ? 1 : 0} evader)`;
    $('drone-count').dataset.count = String(count);
    $('r-capture').textContent = `${run.rCapture.toFixed(2)} m`;
    $('two-r-safe').textContent = `${(2 * run.rSafe).toFixed(2)} m`;
    const verdict = $('verdict');
    if (run.captureTime !== null) {
      const by = run.referee.captured_by >= 0 ? ` by drone ${run.referee.captured_by}` : '';
      verdict.textContent = `captured at ${run.captureTime.toFixed(2)} s${by}`;
      verdict.className = 'row captured';
    } else {
      verdict.textContent = `not captured (${run.referee.reason || run.referee.phase || 'no verdict'})`;
    }
    const table = $('drones');
    this.healthCells = this.views.map((view) => {
      const row = table.insertRow();
      const swatch = row.insertCell();
      swatch.innerHTML = `<span class="swatch" style="background:#${view.colour.getHexString()}"></span>`;
      row.insertCell().textContent = `drone ${view.drone.id} ${view.drone.role}`;
      return row.insertCell();
    });
  }

  setUpTimeline() {
    const run = this.run;
    const scrub = $('scrub');
    scrub.min = String(run.tStart);
    scrub.max = String(run.tEnd);
    scrub.value = String(run.tStart);
    scrub.addEventListener('input', () => this.seek(Number(scrub.value)));
    $('play').addEventListener('click', () => this.setPlaying(!this.playing));
    $('speed').addEventListener('change', () => { this.speed = Number($('speed').value); });
    if (run.captureTime !== null) {
      $('to-capture').disabled = false;
      $('to-capture').textContent = `capture (${run.captureTime.toFixed(2)} s)`;
      $('to-capture').addEventListener('click', () => this.seek(run.captureTime));
    }
    window.addEventListener('keydown', (e) => {
      if (e.code === 'Space' && e.target === document.body) {
        e.preventDefault();
        this.setPlaying(!this.playing);
      }
    });
  }

  setUpPlots() {
    const run = this.run;
    const s = run.series;
    const column = (name) => (s && s.columns[name] ? { t: s.columns.t_s, v: s.columns[name] }
      : { t: new Float64Array(0), v: new Float64Array(0) });
    const common = { tStart: run.tStart, tEnd: run.tEnd, captureTime: run.captureTime,
      onSeek: (t) => this.seek(t) };
    this.plots = [
      new Plot($('plot-capture'), { ...common, title: 'capture distance (m)',
        series: column('capture_distance_m'), colour: '#ef5350',
        threshold: { value: run.rCapture, label: 'r_c' } }),
      new Plot($('plot-separation'), { ...common, title: 'min pursuer separation (m)',
        series: column('min_pursuer_separation_m'), colour: '#64b5f6',
        threshold: { value: 2 * run.rSafe, label: '2 r_s' } }),
      new Plot($('plot-clearance'), { ...common, title: 'min obstacle clearance (m)',
        series: column('min_obstacle_clearance_m'), colour: '#81c784',
        threshold: { value: run.rSafe, label: 'r_s' } }),
    ];
  }

  // 'box': the whole of Q; 'evader': the camera keeps its offset from the evader as it flies.
  setCamera(mode) {
    this.cameraMode = mode;
    if (mode === 'evader' && this.run.evader) {
      const e = this.run.positionAt(this.run.evader, this.time) ?? this.home.target.toArray();
      this.controls.target.set(...e);
      this.camera.position.copy(this.controls.target).add(this.followOffset);
    } else {
      this.camera.position.copy(this.home.position);
      this.controls.target.copy(this.home.target);
    }
    this.controls.update();
  }

  follow() {
    if (this.cameraMode !== 'evader' || !this.run.evader) return;
    const e = this.run.positionAt(this.run.evader, this.time);
    if (!e) return;
    const shift = new THREE.Vector3(...e).sub(this.controls.target);
    this.controls.target.add(shift);
    this.camera.position.add(shift);
  }

  setPlaying(on) {
    if (on && this.time >= this.run.tEnd) this.seek(this.run.tStart);
    this.playing = on;
    $('play').textContent = on ? 'pause' : 'play';
  }

  seek(t) {
    this.time = Math.min(this.run.tEnd, Math.max(this.run.tStart, t));
    this.dirty = true;
  }

  resize() {
    const stage = $('stage');
    const w = stage.clientWidth;
    const h = stage.clientHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / Math.max(1, h);
    this.camera.updateProjectionMatrix();
    for (const p of this.plots) p.background = null;
    this.dirty = true;
  }

  update() {
    const run = this.run;
    const t = this.time;
    const L = this.layers;
    this.map.visible = L['show-map'];
    const at = [0, 0, 0];
    this.views.forEach((view, i) => {
      const d = view.drone;
      const p = run.positionAt(d, t, at);
      const present = p !== null;
      view.body.visible = present;
      view.sphere.visible = present && L['show-spheres'];
      if (present) {
        view.body.position.set(...p);
        view.sphere.position.set(...p);
        const k = Math.max(0, run.stateIndexAt(d, t));
        const q = d.states.q;
        view.body.quaternion.set(q[4 * k + 1], q[4 * k + 2], q[4 * k + 3], q[4 * k]);
        this.healthCells[i].textContent = HEALTH[d.states.health[k]] ?? '?';
      } else {
        this.healthCells[i].textContent = t < d.states.t[0] ? 'not started' : 'no state';
      }
      const k = run.stateIndexAt(d, t);
      view.trail.geometry.setDrawRange(0, k + 1);
      view.trail.visible = L['show-trails'];
      const plan = present ? run.planAt(d, t) : null;
      const evader = d.role === 'evader';
      const showRegion = evader ? L['show-evader-region'] && this.evaderView === 'own'
        : L['show-regions'];
      if (plan && showRegion) view.region.show(plan.own, plan);
      else view.region.hide();
      if (plan && !evader && L['show-shared'] && plan.sharedFace >= 0 &&
          plan.sharedFace < plan.evader.faces.length)
        view.shared.show(plan.evader, plan, plan.sharedFace);
      else view.shared.hide();
      view.path.visible = view.goal.visible = plan !== null && L['show-paths'];
      if (plan && view.planKey !== plan) {
        view.planKey = plan;
        view.path.geometry.dispose();
        view.path.geometry = new THREE.BufferGeometry();
        view.path.geometry.setAttribute('position', new THREE.BufferAttribute(plan.path, 3));
        view.path.computeLineDistances();
        view.goal.position.set(...plan.goal);
      }
    });
    const seer = this.evaderView === 'own' ? null
      : run.pursuers.find((d) => String(d.id) === this.evaderView);
    const seen = seer && L['show-evader-region'] && run.positionAt(seer, t) ? run.planAt(seer, t)
      : null;
    if (seen) this.evaderSeen.show(seen.evader, seen);
    else this.evaderSeen.hide();
    // What the evader-region layer shows, for scripts: its faces, and whose view it is.
    const evaderPlan = run.evader && run.positionAt(run.evader, t) ? run.planAt(run.evader, t) : null;
    const shown = seer ? seen?.evader : evaderPlan?.own;
    $('evader-view').dataset.faces = String(shown && L['show-evader-region'] ? shown.faces.length : 0);
    this.captureMark.visible = run.captureTime !== null && t >= run.captureTime;

    const { capture, separation } = run.distancesAt(t);
    const metres = (v) => (v === null ? '-' : `${v.toFixed(3)} m`);
    $('capture-distance').textContent = metres(capture);
    $('capture-distance').dataset.value = capture === null ? '' : String(capture);
    $('separation').textContent = metres(separation);
    $('separation').dataset.value = separation === null ? '' : String(separation);
    $('clearance').textContent = metres(run.seriesAt('min_obstacle_clearance_m', t));
    $('time').textContent = `t = ${t.toFixed(2)} s / ${run.tEnd.toFixed(2)} s`;
    $('time').dataset.value = String(t);
    if (document.activeElement !== $('scrub')) $('scrub').value = String(t);
    viewer.time = t;
  }

  frame(now) {
    if (this.last !== undefined && this.playing) {
      this.seek(this.time + (this.speed * (now - this.last)) / 1000);
      if (this.time >= this.run.tEnd) this.setPlaying(false);
    }
    this.last = now;
    if (this.dirty) {
      this.update();
      this.follow();
      this.dirty = false;
    }
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    for (const p of this.plots) p.draw(this.time);
  }
}

// How much of the 3-D canvas is drawn: pixels that differ from the background.
function pixelStats(canvas) {
  const c = document.createElement('canvas');
  c.width = canvas.width;
  c.height = canvas.height;
  const g = c.getContext('2d');
  g.drawImage(canvas, 0, 0);
  const data = g.getImageData(0, 0, c.width, c.height).data;
  const hex = BACKGROUND.getHex();  // sRGB, as the canvas holds it
  const bg = [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255];
  let drawn = 0;
  const colours = new Set();
  for (let i = 0; i < data.length; i += 4) {
    const d = Math.abs(data[i] - bg[0]) + Math.abs(data[i + 1] - bg[1]) +
              Math.abs(data[i + 2] - bg[2]);
    if (d > 24) {
      ++drawn;
      colours.add(((data[i] >> 4) << 8) | ((data[i + 1] >> 4) << 4) | (data[i + 2] >> 4));
    }
  }
  return { width: c.width, height: c.height, drawn, fraction: drawn / (c.width * c.height),
    colours: colours.size };
}

function start(files) {
  const run = parseRun(files);
  const v = new Viewer(run);
  viewer.droneCount = run.drones.length;
  viewer.captureTime = run.captureTime;
  viewer.rCapture = run.rCapture;
  viewer.pixelStats = () => pixelStats(v.renderer.domElement);
  $('message').classList.add('hidden');
  $('picker').remove();  // one run per page: reload to open another
  const loop = (now) => {
    v.frame(now);
    if (!viewer.ready) {
      viewer.ready = true;
      viewer.loadMs = performance.now();
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}

function fail(e) {
  viewer.error = String(e.message ?? e);
  $('message').classList.remove('hidden');
  $('message-text').innerHTML = '';
  const div = document.createElement('div');
  div.className = 'error';
  div.textContent = viewer.error;
  $('message-text').append(div);
  console.error(e);
}

function main() {
  const packed = window.SPRR_RUN;
  if (packed && packed.files) {
    try {
      const files = {};
      for (const [name, b64] of Object.entries(packed.files)) files[name] = decodeBase64(b64);
      start(files);
    } catch (e) {
      fail(e);
    }
    return;
  }
  $('message-text').textContent = 'No run packed beside this page (deploy/view.sh RUN_FOLDER packs one).';
  $('picker').style.display = '';
  $('folder').addEventListener('change', async (event) => {
    try {
      const files = {};
      for (const f of event.target.files) {
        if (isRunFile(f.name)) files[f.name] = new Uint8Array(await f.arrayBuffer());
      }
      start(files);
    } catch (e) {
      fail(e);
    }
  });
}

main();
