// The viewer's reader (deploy/viewer/src/replay.js) and run model (src/run.js) on replay records
// written here byte by byte in the layout of agents/core/replay.h: every field read back,
// frames cut off or of an unknown kind, malformed frames refused by name and offset, and the
// positions the page shows between, after and across gaps in a drone's states. Plain Node, no
// packages; ctest viewer_run_model.
import assert from 'node:assert/strict';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const viewer = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../../deploy/viewer');
const { readReplay } = await import(path.join(viewer, 'src/replay.js'));
const { parseRun } = await import(path.join(viewer, 'src/run.js'));

const Q = 0.001;  // quantum_m
class Writer {
  constructor(id, role) {
    this.bytes = [];
    const header = Buffer.from(JSON.stringify({ id, role, quantum_m: Q, origin_m: [0, 0, 0],
      path_dt_s: 0.1 }));
    this.raw(Buffer.from('SPRRRPL1'));
    this.u32(header.length);
    this.raw(header);
  }
  raw(b) { for (const x of b) this.bytes.push(x); }
  u8(v) { this.bytes.push(v & 255); }
  u16(v) { const b = Buffer.alloc(2); b.writeUInt16LE(v); this.raw(b); }
  i16(v) { const b = Buffer.alloc(2); b.writeInt16LE(v); this.raw(b); }
  u32(v) { const b = Buffer.alloc(4); b.writeUInt32LE(v); this.raw(b); }
  f32(v) { const b = Buffer.alloc(4); b.writeFloatLE(v); this.raw(b); }
  f64(v) { const b = Buffer.alloc(8); b.writeDoubleLE(v); this.raw(b); }
  point(p) { for (const x of p) this.u16(Math.round(x / Q)); }
  frame(kind, body) {
    const w = new Writer(0, 'pursuer');
    w.bytes = [];
    body(w);
    this.u8(kind);
    this.u32(w.bytes.length);
    this.raw(w.bytes);
  }
  state(t, p, v) {
    this.frame(1, (w) => {
      w.f64(t); w.point(p);
      for (const x of v) w.i16(Math.round(x / 0.001));
      for (const x of [1, 0, 0, 0]) w.i16(Math.round(x * 32767));
      w.u8(2);
    });
  }
  // A unit cube at `at` (8 vertices, 6 square faces), shared face `shared` of the evader's.
  plan(t, at, shared) {
    const cube = (w) => {
      w.u16(8);
      for (let i = 0; i < 8; ++i) w.point([at[0] + (i & 1), at[1] + ((i >> 1) & 1), at[2] + (i >> 2)]);
      const faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
      w.u16(faces.length);
      faces.forEach((loop, f) => { w.u8(f < 4 ? 2 : 3); w.i16(f); w.u8(4); loop.forEach((i) => w.u8(i)); });
    };
    this.frame(2, (w) => {
      w.f64(t); w.u8(2); w.u8(0); w.point(at); w.i16(shared);
      cube(w); cube(w);
      w.u16(2); w.point(at); w.point([at[0] + 1, at[1], at[2]]);
      w.f32(1.5);
    });
  }
  get data() { return Uint8Array.from(this.bytes); }
}

// Every field read back.
{
  const w = new Writer(3, 'pursuer');
  w.state(0.5, [1, 2, 3], [0.25, -0.5, 1]);
  w.plan(0.6, [4, 5, 1], 2);
  const r = readReplay(w.data, 'x.bin');
  assert.equal(r.header.id, 3);
  assert.equal(r.states.n, 1);
  assert.equal(r.states.t[0], 0.5);
  assert.deepEqual([...r.states.p].map((x) => +x.toFixed(4)), [1, 2, 3]);
  assert.deepEqual([...r.states.v].map((x) => +x.toFixed(4)), [0.25, -0.5, 1]);
  assert.equal(r.states.q[0], 1);
  assert.equal(r.plans.length, 1);
  const plan = r.plans[0];
  assert.equal(plan.sharedFace, 2);
  assert.equal(plan.own.faces.length, 6);
  assert.deepEqual(plan.own.faces[1], { kind: 'obstacle', id: 1, loop: [4, 5, 7, 6] });
  assert.equal(plan.own.faces[5].kind, 'peer');
  assert.equal(plan.path.length, 6);
  assert.equal(plan.trajectoryS, 1.5);
  assert.equal(r.cutOff, false);
}
// A frame cut off at the end is dropped and reported; a frame of an unknown kind is skipped.
{
  const w = new Writer(0, 'pursuer');
  w.state(0, [1, 1, 1], [0, 0, 0]);
  w.frame(9, (f) => f.u32(7));
  w.state(0.02, [1, 1, 1], [0, 0, 0]);
  const whole = w.data;
  assert.equal(readReplay(whole, 'x').states.n, 2);
  const cut = readReplay(whole.subarray(0, whole.length - 3), 'x');
  assert.equal(cut.states.n, 1);
  assert.equal(cut.cutOff, true);
}
// Malformed: named with the file and the frame's byte offset.
{
  const w = new Writer(0, 'pursuer');
  w.state(0, [1, 1, 1], [0, 0, 0]);
  const at = w.bytes.length;
  w.frame(1, (f) => f.u16(5));
  assert.throws(() => readReplay(w.data, 'd_0.bin'), { message: `d_0.bin: frame at byte ${at} is malformed` });
  assert.throws(() => readReplay(Buffer.from('x,y,z\n'), 'm.bin'), /m.bin: not a replay file/);
  const bad = new Writer(0, 'pursuer');
  bad.plan(0, [1, 1, 1], 0);
  bad.bytes[bad.bytes.length - 4 - 12 - 2 - 1] = 99;  // a loop index past the vertices
  assert.throws(() => readReplay(bad.data, 'p.bin'), /p.bin: frame at byte \d+ is malformed/);
}

// The run model: positions between states follow the cubic through both positions and
// velocities (exact for cubic motion), a gap longer than 1 s hides the drone, a killed drone
// disappears 1 s after its last state, and the run lasts until the referee's verdict.
{
  const motion = (t) => [1 + t * t * t / 10, 2 + t, 3];
  const speed = (t) => [3 * t * t / 10, 1, 0];
  const pursuer = new Writer(0, 'pursuer');
  const evader = new Writer(1, 'evader');
  for (let k = 0; k <= 50; ++k) {
    const t = 0.1 * k;
    if (t > 2.0 && t < 3.55) continue;  // frozen from 2.0 s to 3.6 s
    pursuer.state(t, motion(t), speed(t));
  }
  for (let k = 0; k <= 30; ++k) evader.state(0.1 * k, [10, 10, 1], [0, 0, 0]);  // killed at 3 s
  pursuer.plan(0.05, [1, 2, 3], 1);
  const referee = { captured: true, capture_time_s: 5.25, r_capture_m: 0.4, r_safe_m: 0.3,
    num_pursuers: 1, world: { min_m: [0, 0, 0], max_m: [20, 20, 5] } };
  const run = parseRun({ 'referee.json': Buffer.from(JSON.stringify(referee)),
    'drone_0_replay.bin': pursuer.data, 'drone_1_replay.bin': evader.data });
  assert.equal(run.tEnd, 5.25);
  const [p, e] = run.drones;
  const got = run.positionAt(p, 1.234);
  motion(1.234).forEach((x, i) => assert.ok(Math.abs(got[i] - x) < 2e-3, `cubic at 1.234: ${got} vs ${motion(1.234)}`));
  assert.ok(run.positionAt(p, 2.5) !== null, 'within 1 s of its last state before the gap');
  assert.equal(run.positionAt(p, 3.2), null, 'frozen for more than 1 s: not shown');
  assert.ok(run.positionAt(p, 3.7) !== null, 'shown again once its states resume');
  assert.ok(run.positionAt(e, 3.9) !== null);
  assert.equal(run.positionAt(e, 4.1), null, 'killed at 3 s: gone after 4 s');
  assert.equal(run.positionAt(p, -0.1), null, 'nothing before its first state');
  assert.equal(run.distancesAt(4.5).capture, null, 'no capture distance without the evader');
  assert.equal(run.planAt(p, 0.01), null);
  assert.equal(run.planAt(p, 4).sharedFace, 1);
}
console.log('run_model_test: all checks passed');
