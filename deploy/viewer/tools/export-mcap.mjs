// export-mcap.mjs RUN_FOLDER [OUT.mcap]: a run folder as an MCAP file that Foxglove opens with
// nothing else installed: JSON messages with Foxglove's own JSON schemas (@foxglove/schemas).
//
//   /map                 foxglove.PointCloud    the map points (x, y, z float32), once
//   /world               foxglove.SceneUpdate   Q's box, once
//   /tf                  foxglove.FrameTransform every state: world -> drone_<K>
//   /drones              foxglove.SceneUpdate   each drone's body and safety sphere (r_s), locked
//                                               to its frame, once
//   /drone_<K>/pose      foxglove.PoseInFrame   every state the drone recorded
//   /drone_<K>/region    foxglove.SceneUpdate   every adopted replan: its region, the face it
//                                               shares with the evader's region, its trajectory
//                                               and its goal
//   /referee             sprr.RefereeSample     the referee's series (capture distance,
//                                               separation, clearance), for the Plot panel
//   /events              foxglove.Log           the capture, and the end of the run
// Message times are the run's wall clock: referee.json's epoch_ns plus mission time.
import fs from 'node:fs';
import path from 'node:path';
import { McapWriter } from '@mcap/core';
import * as schemas from '@foxglove/schemas/jsonschema.js';
import { cutOffNote, parseRun } from '../src/run.js';
import { readRunFiles } from './run-folder.js';

const WORLD = 'world';
const REFEREE_SAMPLE_SCHEMA = {
  title: 'sprr.RefereeSample',
  description: 'One sample of the referee of an SPRR run (referee.csv)',
  type: 'object',
  properties: {
    timestamp: { type: 'object', properties: { sec: { type: 'integer' }, nsec: { type: 'integer' } } },
    capture_distance_m: { type: 'number' },
    min_pursuer_separation_m: { type: 'number' },
    min_obstacle_clearance_m: { type: 'number' },
    evader_volume_m3: { type: 'number' },
    rejected_messages: { type: 'number' },
  },
};

class FileWritable {
  constructor(file) {
    this.fd = fs.openSync(file, 'w');
    this.at = 0n;
  }
  async write(buffer) {
    fs.writeSync(this.fd, buffer);
    this.at += BigInt(buffer.byteLength);
  }
  position() { return this.at; }
  close() { fs.closeSync(this.fd); }
}

const vec = (a, o = 0) => ({ x: a[o], y: a[o + 1], z: a[o + 2] });
const rgba = (hex, a) => ({ r: ((hex >> 16) & 255) / 255, g: ((hex >> 8) & 255) / 255,
  b: (hex & 255) / 255, a });
const IDENTITY = { position: { x: 0, y: 0, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } };
const EVADER = 0xef5350;
const SHARED = 0xffd54f;
const PURSUERS = [0x42a5f5, 0x66bb6a, 0xffa726, 0xab47bc, 0x26c6da, 0xd4e157, 0x8d6e63,
  0xec407a];

// Polytope faces as a triangle list (fans over each loop), optionally only face `only`.
function triangles(poly, only = -1) {
  const points = [];
  poly.faces.forEach((face, f) => {
    if (only >= 0 && f !== only) return;
    const l = face.loop;
    for (let i = 1; i + 1 < l.length; ++i)
      for (const k of [l[0], l[i], l[i + 1]]) points.push(vec(poly.vertices, 3 * k));
  });
  return points;
}

export async function exportMcap(folder, out) {
  const run = parseRun(readRunFiles(folder));
  const epochNs = BigInt(run.referee.epoch_ns ?? 0);
  const nsOf = (t) => epochNs + BigInt(Math.round(t * 1e9));
  const stamp = (t) => {
    const ns = nsOf(t);
    return { sec: Number(ns / 1000000000n), nsec: Number(ns % 1000000000n) };
  };
  const messages = [];  // [t, channel, object], written in time order
  const writable = new FileWritable(out);
  const writer = new McapWriter({ writable, useStatistics: true, useChunks: true,
    useChunkIndex: true, useMessageIndex: true, useSummaryOffsets: true });
  await writer.start({ profile: '', library: 'sprr export-mcap' });
  const schemaIds = new Map();
  const schemaId = async (schema) => {
    if (!schemaIds.has(schema.title)) {
      schemaIds.set(schema.title, await writer.registerSchema({ name: schema.title,
        encoding: 'jsonschema', data: new TextEncoder().encode(JSON.stringify(schema)) }));
    }
    return schemaIds.get(schema.title);
  };
  const channel = async (topic, schema) => writer.registerChannel({ topic,
    schemaId: await schemaId(schema), messageEncoding: 'json', metadata: new Map() });

  const lo = run.worldMin;
  const hi = run.worldMax;
  const t0 = run.tStart;

  const mapChannel = await channel('/map', schemas.PointCloud);
  const map = Buffer.from(run.map.buffer, run.map.byteOffset, run.map.byteLength);
  messages.push([t0, mapChannel, { timestamp: stamp(t0), frame_id: WORLD, pose: IDENTITY,
    point_stride: 12, fields: ['x', 'y', 'z'].map((name, i) => ({ name, offset: 4 * i, type: 7 })),
    data: map.toString('base64') }]);

  const worldChannel = await channel('/world', schemas.SceneUpdate);
  const size = [0, 1, 2].map((i) => hi[i] - lo[i]);
  messages.push([t0, worldChannel, { deletions: [], entities: [{ timestamp: stamp(t0),
    frame_id: WORLD, id: 'Q', lifetime: { sec: 0, nsec: 0 }, frame_locked: false,
    metadata: [], arrows: [], cylinders: [], lines: [], spheres: [], texts: [], triangles: [],
    models: [], cubes: [{ pose: { position: vec([0, 1, 2].map((i) => (lo[i] + hi[i]) / 2)),
      orientation: IDENTITY.orientation }, size: vec(size), color: rgba(0x8899aa, 0.06) }] }] }]);

  const tfChannel = await channel('/tf', schemas.FrameTransform);
  const dronesChannel = await channel('/drones', schemas.SceneUpdate);
  const entity = (t, frame, id, extra) => ({ timestamp: stamp(t), frame_id: frame, id,
    lifetime: { sec: 0, nsec: 0 }, frame_locked: frame !== WORLD, metadata: [], arrows: [],
    cubes: [], cylinders: [], lines: [], spheres: [], texts: [], triangles: [], models: [],
    ...extra });
  const bodies = [];
  let pursuer = 0;
  const colours = new Map();
  for (const d of run.drones) {
    colours.set(d.id, d.role === 'evader' ? EVADER : PURSUERS[pursuer++ % PURSUERS.length]);
    const colour = colours.get(d.id);
    const frame = `drone_${d.id}`;
    bodies.push(entity(t0, frame, `${frame}/body`, { spheres: [
      { pose: IDENTITY, size: vec([0.24, 0.24, 0.24]), color: rgba(colour, 1) },
      { pose: IDENTITY, size: vec([2 * run.rSafe, 2 * run.rSafe, 2 * run.rSafe]),
        color: rgba(colour, 0.15) }] }));
    const poseChannel = await channel(`/${frame}/pose`, schemas.PoseInFrame);
    const s = d.states;
    for (let k = 0; k < s.n; ++k) {
      const pose = { position: vec(s.p, 3 * k), orientation: { x: s.q[4 * k + 1],
        y: s.q[4 * k + 2], z: s.q[4 * k + 3], w: s.q[4 * k] } };
      messages.push([s.t[k], poseChannel, { timestamp: stamp(s.t[k]), frame_id: WORLD, pose }]);
      messages.push([s.t[k], tfChannel, { timestamp: stamp(s.t[k]), parent_frame_id: WORLD,
        child_frame_id: frame, translation: pose.position, rotation: pose.orientation }]);
    }
    const regionChannel = await channel(`/${frame}/region`, schemas.SceneUpdate);
    for (const plan of d.plans) {
      const entities = [entity(plan.t, WORLD, `${frame}/region`, {
        triangles: [{ pose: IDENTITY, points: triangles(plan.own), color: rgba(colour, 0.12),
          colors: [], indices: [] }],
        metadata: [{ key: 'faces', value: plan.own.faces.map((f) => `${f.kind}:${f.id}`).join(' ') }] })];
      const deletions = [];
      if (plan.sharedFace >= 0 && plan.sharedFace < plan.evader.faces.length) {
        entities.push(entity(plan.t, WORLD, `${frame}/shared_face`, { triangles: [{
          pose: IDENTITY, points: triangles(plan.evader, plan.sharedFace), color: rgba(SHARED, 0.6),
          colors: [], indices: [] }] }));
      } else {
        deletions.push({ timestamp: stamp(plan.t), type: 0, id: `${frame}/shared_face` });
      }
      const path = [];
      for (let i = 0; i < plan.path.length; i += 3) path.push(vec(plan.path, i));
      entities.push(entity(plan.t, WORLD, `${frame}/trajectory`, {
        lines: path.length >= 2 ? [{ type: 0, pose: IDENTITY, thickness: 0.04,
          scale_invariant: false, points: path, color: rgba(colour, 1), colors: [],
          indices: [] }] : [],
        spheres: [{ pose: { position: vec(plan.goal), orientation: IDENTITY.orientation },
          size: vec([0.2, 0.2, 0.2]), color: rgba(colour, 0.8) }] }));
      messages.push([plan.t, regionChannel, { deletions, entities }]);
    }
  }
  messages.push([t0, dronesChannel, { deletions: [], entities: bodies }]);

  const refereeChannel = await channel('/referee', REFEREE_SAMPLE_SCHEMA);
  if (run.series) {
    const c = run.series.columns;
    for (let r = 0; r < run.series.rows; ++r) {
      const sample = { timestamp: stamp(c.t_s[r]) };
      for (const key of Object.keys(REFEREE_SAMPLE_SCHEMA.properties)) {
        if (key !== 'timestamp' && c[key] && Number.isFinite(c[key][r])) sample[key] = c[key][r];
      }
      messages.push([c.t_s[r], refereeChannel, sample]);
    }
  }
  const eventsChannel = await channel('/events', schemas.Log);
  const log = (t, message) => messages.push([t, eventsChannel, { timestamp: stamp(t), level: 2,
    message, name: 'referee', file: 'referee.json', line: 0 }]);
  if (run.captureTime !== null) {
    const by = run.referee.captured_by >= 0 ? ` by drone ${run.referee.captured_by}` : '';
    log(run.captureTime, `captured at ${run.captureTime.toFixed(3)} s${by}`);
  }
  log(run.tEnd, `run ends: ${run.referee.phase ?? 'unknown phase'}` +
      (run.referee.reason ? ` (${run.referee.reason})` : ''));

  messages.sort((a, b) => a[0] - b[0]);
  const sequence = new Map();
  const encoder = new TextEncoder();
  for (const [t, channelId, object] of messages) {
    const seq = (sequence.get(channelId) ?? 0) + 1;
    sequence.set(channelId, seq);
    const time = nsOf(t);
    await writer.addMessage({ channelId, sequence: seq, logTime: time, publishTime: time,
      data: encoder.encode(JSON.stringify(object)) });
  }
  const verdict = new Map();
  for (const [key, value] of Object.entries(run.referee)) {
    if (typeof value !== 'object' || value === null) verdict.set(key, String(value));
  }
  await writer.addMetadata({ name: 'sprr.referee', metadata: verdict });
  await writer.end();
  writable.close();
  return { run, messages: messages.length, bytes: Number(writable.position()) };
}

if (import.meta.url === `file://${path.resolve(process.argv[1] ?? '')}`) {
  const [folder, outArg] = process.argv.slice(2);
  if (!folder || folder === '--help' || folder === '-h') {
    console.error('usage: export-mcap.mjs RUN_FOLDER [OUT.mcap]   (default OUT: RUN_FOLDER/run.mcap)');
    process.exit(folder ? 0 : 2);
  }
  const out = outArg ?? path.join(folder, 'run.mcap');
  try {
    const { run, messages, bytes } = await exportMcap(folder, out);
    console.log(`${out}: ${run.drones.length} drones, ${messages} messages, ` +
                `${(bytes / 1e6).toFixed(1)} MB${cutOffNote(run)}`);
  } catch (e) {
    console.error(`export-mcap: ${folder}: ${e.message}`);
    process.exit(1);
  }
}
