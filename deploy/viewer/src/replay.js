// The reader of a drone's replay record, drone_<K>_replay.bin (agents/core/replay.h says the
// layout; this is its second reader, for the browser page and the MCAP exporter). Plain
// JavaScript on a Uint8Array: runs in the page and in Node alike.

export const MAGIC = 'SPRRRPL1';
export const FRAME_STATE = 1;
export const FRAME_PLAN = 2;
const STATE_BYTES = 29;  // f64 t, u16 p[3], i16 v[3], i16 q[4], u8 health
const NARROW_LOOP_VERTICES = 255;

// The enums of the C++ side, by their numeric value.
export const FACE_KINDS = ['wall', 'sensing', 'obstacle', 'peer'];
export const HEALTH = ['starting', 'ready', 'flying', 'braking', 'holding', 'fault', 'done'];
export const GOAL_KINDS = ['shared_face', 'chase_evader', 'strike', 'make_room',
  'closest_to_evader', 'encircle_slot', 'evasion', 'hold'];

class Malformed extends Error {}

class Cursor {
  constructor(view, at, end, header) {
    this.view = view;
    this.at = at;
    this.end = end;
    this.header = header;
  }
  need(n) {
    if (this.end - this.at < n) throw new Malformed();
  }
  u8() { this.need(1); return this.view.getUint8(this.at++); }
  u16() { this.need(2); const v = this.view.getUint16(this.at, true); this.at += 2; return v; }
  i16() { this.need(2); const v = this.view.getInt16(this.at, true); this.at += 2; return v; }
  f32() { this.need(4); const v = this.view.getFloat32(this.at, true); this.at += 4; return v; }
  f64() { this.need(8); const v = this.view.getFloat64(this.at, true); this.at += 8; return v; }
  // A quantised point into out[o..o+2].
  point(out, o) {
    const h = this.header;
    for (let i = 0; i < 3; ++i) out[o + i] = h.origin_m[i] + h.quantum_m * this.u16();
  }
  polytope() {
    const nv = this.u16();
    const vertices = new Float32Array(3 * nv);
    for (let i = 0; i < nv; ++i) this.point(vertices, 3 * i);
    const narrow = nv <= NARROW_LOOP_VERTICES;
    const nf = this.u16();
    const faces = new Array(nf);
    for (let f = 0; f < nf; ++f) {
      const kind = this.u8();
      if (kind >= FACE_KINDS.length) throw new Malformed();
      const id = this.i16();
      const loop = new Array(this.u8());
      for (let i = 0; i < loop.length; ++i) {
        loop[i] = narrow ? this.u8() : this.u16();
        if (loop[i] >= nv) throw new Malformed();
      }
      faces[f] = { kind: FACE_KINDS[kind], id, loop };
    }
    return { vertices, faces };
  }
}

function textOf(bytes) {
  return new TextDecoder().decode(bytes);
}

// Reads a replay record. name is for error messages. Returns
//   { header, states: { n, t, p, v, q, health }, plans: [...], cutOff }
// with the states in typed arrays (p and v 3 per state, q 4 per state as w x y z). Throws an Error
// naming the file and the byte offset when it is not a replay record or a frame is malformed; a
// last frame cut off (a killed writer) is dropped and reported as cutOff.
export function readReplay(bytes, name = 'replay') {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.length < MAGIC.length + 4 || textOf(bytes.subarray(0, MAGIC.length)) !== MAGIC)
    throw new Error(`${name}: not a replay file (no ${MAGIC} magic)`);
  const headerSize = view.getUint32(MAGIC.length, true);
  let at = MAGIC.length + 4;
  if (bytes.length - at < headerSize) throw new Error(`${name}: header cut off`);
  let header;
  try {
    header = JSON.parse(textOf(bytes.subarray(at, at + headerSize)));
  } catch (e) {
    throw new Error(`${name}: header is not JSON`);
  }
  if (typeof header !== 'object' || header === null || typeof header.id !== 'number' ||
      typeof header.quantum_m !== 'number' || !Array.isArray(header.origin_m) ||
      header.origin_m.length !== 3)
    throw new Error(`${name}: header is not a replay header (id, quantum_m, origin_m)`);
  at += headerSize;

  // First pass: the frames' places, so that the states go straight into typed arrays.
  const frames = [];
  let cutOff = false;
  let stateCount = 0;
  while (at < bytes.length) {
    if (bytes.length - at < 5) { cutOff = true; break; }
    const kind = view.getUint8(at);
    const size = view.getUint32(at + 1, true);
    if (bytes.length - at - 5 < size) { cutOff = true; break; }
    frames.push(kind, at + 5, size);
    if (kind === FRAME_STATE) ++stateCount;
    at += 5 + size;
  }

  const states = {
    n: 0,
    t: new Float64Array(stateCount),
    p: new Float32Array(3 * stateCount),
    v: new Float32Array(3 * stateCount),
    q: new Float32Array(4 * stateCount),
    health: new Uint8Array(stateCount),
  };
  const plans = [];
  for (let f = 0; f < frames.length; f += 3) {
    const [kind, start, size] = [frames[f], frames[f + 1], frames[f + 2]];
    if (kind !== FRAME_STATE && kind !== FRAME_PLAN) continue;  // a newer writer's frame
    const c = new Cursor(view, start, start + size, header);
    try {
      if (kind === FRAME_STATE) {
        if (size !== STATE_BYTES) throw new Malformed();
        const k = states.n++;
        states.t[k] = c.f64();
        c.point(states.p, 3 * k);
        for (let i = 0; i < 3; ++i) states.v[3 * k + i] = 0.001 * c.i16();
        for (let i = 0; i < 4; ++i) states.q[4 * k + i] = c.i16() / 32767;
        states.health[k] = c.u8();
      } else {
        const plan = { t: c.f64(), health: c.u8(), goalKind: c.u8() };
        plan.goal = [0, 0, 0];
        c.point(plan.goal, 0);
        plan.sharedFace = c.i16();
        plan.own = c.polytope();
        plan.evader = c.polytope();
        const n = c.u16();
        plan.path = new Float32Array(3 * n);
        for (let i = 0; i < n; ++i) c.point(plan.path, 3 * i);
        plan.trajectoryS = c.f32();
        if (c.at !== c.end) throw new Malformed();
        plans.push(plan);
      }
    } catch (e) {
      if (!(e instanceof Malformed)) throw e;
      throw new Error(`${name}: frame at byte ${start - 5} is malformed`);
    }
  }
  return { header, states, plans, cutOff };
}
