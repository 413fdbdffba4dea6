// A run folder as the viewer and the MCAP exporter see it: the referee's verdict and series, the
// map and every drone's replay record, with lookups by mission time. Works on a plain object of
// file name -> Uint8Array, so that the page (files packed into run-data.js, or picked by the user)
// and Node (read from disk) share it.

import { readReplay } from './replay.js';

export const REPLAY_FILE = /^drone_(\d+)_replay\.bin$/;
export const REFEREE_REPORT = 'referee.json';
export const REFEREE_SERIES = 'referee.csv';
export const MAP_POINTS = 'map_points.csv';

// The files a replay reads, by name; any other file of a run folder is left alone.
export function isRunFile(name) {
  return REPLAY_FILE.test(name) || name === REFEREE_REPORT || name === REFEREE_SERIES ||
         name === MAP_POINTS;
}

const text = (bytes) => new TextDecoder().decode(bytes);

// A CSV file with a header row into { columns: {name: Float64Array}, rows }. Cells that are not
// numbers become NaN (an empty clearance before the first sample, say).
export function parseCsv(bytes, name) {
  const lines = text(bytes).split('\n').filter((l) => l.length > 0);
  if (lines.length === 0) throw new Error(`${name}: empty, no header row`);
  const names = lines[0].trim().split(',');
  const rows = lines.length - 1;
  const columns = {};
  for (const n of names) columns[n] = new Float64Array(rows);
  for (let r = 0; r < rows; ++r) {
    const cells = lines[r + 1].split(',');
    for (let c = 0; c < names.length; ++c) {
      const v = cells[c] === undefined || cells[c] === '' ? NaN : Number(cells[c]);
      columns[names[c]][r] = v;
    }
  }
  return { columns, rows };
}

// The index of the last element of the sorted array a that is <= x (-1 if none).
export function lastAtOrBefore(a, x, n = a.length) {
  let lo = 0;
  let hi = n;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (a[mid] <= x) lo = mid + 1;
    else hi = mid;
  }
  return lo - 1;
}

// files: { name: Uint8Array }. Throws an Error naming the file that is missing or wrong.
export function parseRun(files) {
  if (!files[REFEREE_REPORT]) throw new Error(`no ${REFEREE_REPORT}: not a run folder`);
  let referee;
  try {
    referee = JSON.parse(text(files[REFEREE_REPORT]));
  } catch (e) {
    throw new Error(`${REFEREE_REPORT}: not JSON (${e.message})`);
  }
  const drones = [];
  for (const name of Object.keys(files)) {
    if (!REPLAY_FILE.test(name)) continue;
    const replay = readReplay(files[name], name);
    drones.push({ name, id: replay.header.id, role: replay.header.role, ...replay });
  }
  if (drones.length === 0) throw new Error('no drone_<K>_replay.bin: the run was not recorded');
  drones.sort((a, b) => a.id - b.id);
  const series = files[REFEREE_SERIES] ? parseCsv(files[REFEREE_SERIES], REFEREE_SERIES) : null;
  let map = new Float32Array(0);
  if (files[MAP_POINTS]) {
    const m = parseCsv(files[MAP_POINTS], MAP_POINTS);
    map = new Float32Array(3 * m.rows);
    for (let i = 0; i < m.rows; ++i) {
      map[3 * i] = m.columns.x[i];
      map[3 * i + 1] = m.columns.y[i];
      map[3 * i + 2] = m.columns.z[i];
    }
  }
  let tStart = Infinity;
  let tEnd = -Infinity;
  for (const d of drones) {
    if (d.states.n === 0) continue;
    tStart = Math.min(tStart, d.states.t[0]);
    tEnd = Math.max(tEnd, d.states.t[d.states.n - 1]);
  }
  if (!Number.isFinite(tStart)) throw new Error('no drone recorded a state');
  // The run ends with the referee's last sample or its verdict, a few ms after the last state.
  if (series && series.rows > 0) tEnd = Math.max(tEnd, series.columns.t_s[series.rows - 1]);
  if (referee.captured && Number.isFinite(referee.capture_time_s))
    tEnd = Math.max(tEnd, referee.capture_time_s);
  return new Run(referee, series, map, drones, Math.max(0, tStart), tEnd);
}

// What a reader says of drones whose record was cut off by a killed writer ('' if none).
export function cutOffNote(run) {
  const cut = run.drones.filter((d) => d.cutOff).map((d) => d.name);
  return cut.length ? ` (cut off at the end, last frame dropped: ${cut.join(', ')})` : '';
}

// How long after a state a drone without a newer one still counts as present: a killed drone
// disappears, a frozen one disappears until its states resume.
const GONE_AFTER_S = 1.0;

export class Run {
  constructor(referee, series, map, drones, tStart, tEnd) {
    this.referee = referee;
    this.series = series;
    this.map = map;
    this.drones = drones;
    this.tStart = tStart;
    this.tEnd = tEnd;
    this.evader = drones.find((d) => d.role === 'evader') ?? null;
    this.pursuers = drones.filter((d) => d.role !== 'evader');
    this.rCapture = referee.r_capture_m ?? 0.4;
    this.rSafe = referee.r_safe_m ?? 0.3;
    this.captureTime = referee.captured ? referee.capture_time_s : null;
    // Q, the world box: referee.json's world.min_m and max_m.
    const world = referee.world ?? {};
    this.worldMin = world.min_m ?? [0, 0, 0];
    this.worldMax = world.max_m ?? [25, 25, 5];
  }

  // A drone's position at time t: between two states the cubic that matches both positions and
  // velocities; after its last state, or before a gap in its states (a frozen or cut-off
  // drone), that state's velocity for at most one state period (the record's last state can
  // be a few ms before the run's end). null before its first state and from GONE_AFTER_S after
  // a state with no next one in that time.
  positionAt(drone, t, out = [0, 0, 0]) {
    const s = drone.states;
    if (s.n === 0 || t < s.t[0]) return null;
    const k = lastAtOrBefore(s.t, t, s.n);
    const p = s.p;
    const v = s.v;
    if (k >= s.n - 1 || s.t[k + 1] - s.t[k] > GONE_AFTER_S) {
      if (t > s.t[k] + GONE_AFTER_S) return null;
      const period = k > 0 ? s.t[k] - s.t[k - 1] : 0;
      const dt = Math.min(t - s.t[k], period);
      for (let i = 0; i < 3; ++i) out[i] = p[3 * k + i] + dt * v[3 * k + i];
      return out;
    }
    const h = s.t[k + 1] - s.t[k];
    if (!(h > 0)) {
      for (let i = 0; i < 3; ++i) out[i] = p[3 * k + i];
      return out;
    }
    // Cubic Hermite basis at a = (t - t_k) / h.
    const a = (t - s.t[k]) / h;
    const a2 = a * a;
    const a3 = a2 * a;
    const h00 = 2 * a3 - 3 * a2 + 1;
    const h10 = a3 - 2 * a2 + a;
    const h01 = -2 * a3 + 3 * a2;
    const h11 = a3 - a2;
    for (let i = 0; i < 3; ++i) {
      out[i] = h00 * p[3 * k + i] + h10 * h * v[3 * k + i] + h01 * p[3 * (k + 1) + i] +
               h11 * h * v[3 * (k + 1) + i];
    }
    return out;
  }

  // The index of the state in force at t (the last at or before it), -1 before the first.
  stateIndexAt(drone, t) {
    return lastAtOrBefore(drone.states.t, t, drone.states.n);
  }

  // The plan in force at t: the last one adopted at or before it, or null.
  planAt(drone, t) {
    if (!drone.planTimes) drone.planTimes = Float64Array.from(drone.plans, (p) => p.t);
    const k = lastAtOrBefore(drone.planTimes, t);
    return k < 0 ? null : drone.plans[k];
  }

  // From the drones' own records: the distance from the evader to the nearest pursuer and the
  // smallest distance between two pursuers at t (null where it cannot be measured).
  distancesAt(t) {
    const e = this.evader ? this.positionAt(this.evader, t) : null;
    const ps = [];
    for (const d of this.pursuers) {
      const p = this.positionAt(d, t);
      if (p) ps.push(p);
    }
    let capture = null;
    let separation = null;
    for (let i = 0; i < ps.length; ++i) {
      if (e) {
        const dc = Math.hypot(ps[i][0] - e[0], ps[i][1] - e[1], ps[i][2] - e[2]);
        capture = capture === null ? dc : Math.min(capture, dc);
      }
      for (let j = i + 1; j < ps.length; ++j) {
        const ds = Math.hypot(ps[i][0] - ps[j][0], ps[i][1] - ps[j][1], ps[i][2] - ps[j][2]);
        separation = separation === null ? ds : Math.min(separation, ds);
      }
    }
    return { capture, separation };
  }

  // The referee's sample of column at t (the last at or before it), or null.
  seriesAt(column, t) {
    if (!this.series || !this.series.columns[column]) return null;
    const k = lastAtOrBefore(this.series.columns.t_s, t);
    if (k < 0) return null;
    const v = this.series.columns[column][k];
    return Number.isFinite(v) ? v : null;
  }
}
