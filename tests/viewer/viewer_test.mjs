// The replay page and the MCAP export on a real run made here, in Debian's headless Chromium
// (puppeteer-core) and read back with @mcap/core. Run by ctest (tests/CMakeLists.txt):
//
//   node viewer_test.mjs --bin BUILD/bin --out DIR --kind sim|launch
//
// sim: sprr_sim records one full-fidelity SPRR trial (a capture) and a 120 s trial that ends
// uncaptured (its page load time is reported). launch: the default scenario as separate
// processes over DDS (sprr_launch); the page's and the MCAP's numbers are then checked against
// the drones' own CSV logs and reports too, and the screenshot at the capture moment is the
// README's. Each check prints a line; any failure exits 1. DIR/<kind>_result.json keeps the
// figures (load times, pixels drawn, capture distance, MCAP counts).
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '../..');
const viewerDir = path.join(root, 'deploy/viewer');
const require = createRequire(path.join(viewerDir, 'package.json'));

function arg(name, fallback) {
  const i = process.argv.indexOf(name);
  return i >= 0 && i + 1 < process.argv.length ? process.argv[i + 1] : fallback;
}
const bin = path.resolve(arg('--bin', path.join(root, 'build/bin')));
const out = path.resolve(arg('--out', '/tmp/sprr_viewer_test'));
const kind = arg('--kind', 'sim');
const chromiumPath = arg('--chromium', '/usr/bin/chromium');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
  return ok;
}
function run(cmd, args, opts = {}) {
  const r = spawnSync(cmd, args, { encoding: 'utf8', ...opts });
  if (r.error) throw new Error(`${cmd}: ${r.error.message}`);
  return r;
}
function mustRun(cmd, args, opts = {}) {
  const r = run(cmd, args, opts);
  if (r.status !== 0)
    throw new Error(`${path.basename(cmd)} ${args.join(' ')} exited ${r.status}:\n${r.stdout}\n${r.stderr}`);
  return r;
}

function readCsv(file) {
  const lines = fs.readFileSync(file, 'utf8').trim().split('\n');
  const names = lines[0].split(',');
  return lines.slice(1).map((l) => {
    const cells = l.split(',');
    return Object.fromEntries(names.map((n, i) => [n, cells[i]]));
  });
}

// The run folders this test opens: [{ name, folder, captured }].
function makeRuns() {
  fs.rmSync(out, { recursive: true, force: true });
  fs.mkdirSync(out, { recursive: true });
  if (kind === 'launch') {
    const folder = path.join(out, 'launch_run');
    const r = run(path.join(bin, 'sprr_launch'),
      [path.join(root, 'deploy/scenarios/default.yaml'), '--out', folder, '--quiet',
        '--domain', '226', '--bin-dir', bin], { timeout: 600000 });
    if (r.status !== 0) throw new Error(`sprr_launch exited ${r.status}:\n${r.stdout}\n${r.stderr}`);
    return [{ name: 'launch', folder, captured: true }];
  }
  const sim = (seed0, t) => {
    const dir = path.join(out, `sim_${seed0}`);
    mustRun(path.join(bin, 'sprr_sim'), ['--fidelity', 'full', '--method', 'sprr', '--policy',
      'mcp', '--trials', '1', '--seed0', String(seed0), '--record', '0', '--t-limit', String(t),
      '--out', dir, '--quiet'], { timeout: 600000 });
    return path.join(dir, 'replay', 'sprr_mcp_4p_0');
  };
  // Seed 1 is captured at about 26 s; seed 34 is not captured within 120 s (deploy/results,
  // exp2-full trial 33): a whole 120 s run for the load time.
  return [{ name: 'sim', folder: sim(1, 120), captured: true },
    { name: 'sim_120s', folder: sim(34, 120), captured: false }];
}

function replayFiles(folder) {
  return fs.readdirSync(folder).filter((n) => /^drone_\d+_replay\.bin$/.test(n)).sort();
}

async function openPage(browser, url) {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 860 });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url, { waitUntil: 'load', timeout: 60000 });
  await page.waitForFunction(() => window.sprrViewer && (window.sprrViewer.ready ||
    window.sprrViewer.error), { timeout: 60000 });
  const viewer = await page.evaluate(() => ({ ready: window.sprrViewer.ready,
    error: window.sprrViewer.error, loadMs: window.sprrViewer.loadMs,
    droneCount: window.sprrViewer.droneCount, captureTime: window.sprrViewer.captureTime,
    rCapture: window.sprrViewer.rCapture }));
  return { page, viewer, errors };
}

const frames = (page, n = 3) => page.evaluate((k) => new Promise((resolve) => {
  const step = (i) => (i === 0 ? resolve() : requestAnimationFrame(() => step(i - 1)));
  step(k);
}), n);

async function scrubTo(page, t) {
  await page.evaluate((time) => {
    const s = document.getElementById('scrub');
    s.value = String(time);
    s.dispatchEvent(new Event('input', { bubbles: true }));
  }, t);
  await frames(page);
  return page.evaluate(() => ({
    time: Number(document.getElementById('time').dataset.value),
    capture: Number(document.getElementById('capture-distance').dataset.value),
    captureText: document.getElementById('capture-distance').textContent,
  }));
}

// The capture distance at t from the drones' own CSV logs (launched runs): each drone's row
// nearest to t.
function csvCaptureDistance(folder, referee, t) {
  const at = (id) => {
    const rows = readCsv(path.join(folder, `drone_${id}.csv`));
    let best = rows[0];
    for (const r of rows) if (Math.abs(r.t_s - t) < Math.abs(best.t_s - t)) best = r;
    return [Number(best.x), Number(best.y), Number(best.z), Number(best.t_s)];
  };
  const e = at(referee.num_pursuers);
  let d = Infinity;
  for (let i = 0; i < referee.num_pursuers; ++i) {
    const p = at(i);
    d = Math.min(d, Math.hypot(p[0] - e[0], p[1] - e[1], p[2] - e[2]));
  }
  return d;
}

// The coarsest position quantum of a run's replay records (their headers).
async function replayQuantum(files) {
  const { readReplay } = await import(path.join(viewerDir, 'src/replay.js'));
  return Math.max(...files.map((f) =>
    readReplay(new Uint8Array(fs.readFileSync(f)), path.basename(f)).header.quantum_m));
}

async function checkPage(browser, r, result) {
  const folder = r.folder;
  const referee = JSON.parse(fs.readFileSync(path.join(folder, 'referee.json'), 'utf8'));
  const view = run(path.join(root, 'deploy/view.sh'), [folder], { env: { ...process.env,
    BUILD_DIR: path.resolve(bin, '..') } });
  if (!check(view.status === 0, `${r.name}: deploy/view.sh made the page (${view.stderr.trim()})`))
    return;
  const index = path.join(folder, 'view', 'index.html');
  const { page, viewer, errors } = await openPage(browser, `file://${index}`);
  check(viewer.ready && viewer.error === null,
    `${r.name}: the page opens the run from file:// (${viewer.error ?? 'no error'})`);
  check(errors.length === 0, `${r.name}: no script errors (${errors.join('; ')})`);
  result.load_ms = viewer.loadMs;
  console.log(`     ${r.name}: loaded and drawn ${viewer.loadMs.toFixed(0)} ms after navigation`);
  const files = replayFiles(folder);
  const count = await page.$eval('#drone-count', (e) => Number(e.dataset.count));
  check(count === files.length && count === referee.num_pursuers + 1 &&
        viewer.droneCount === count,
  `${r.name}: the page shows ${count} drones, the run has ${files.length} replay files and ` +
        `${referee.num_pursuers} pursuers + the evader`);
  const pixels = await page.evaluate(() => window.sprrViewer.pixelStats());
  result.pixels = pixels;
  check(pixels.fraction > 0.05 && pixels.colours >= 12,
    `${r.name}: the canvas draws: ${(100 * pixels.fraction).toFixed(1)} % of ` +
        `${pixels.width}x${pixels.height} pixels, ${pixels.colours} colours`);

  if (r.captured) {
    check(referee.captured && viewer.captureTime === referee.capture_time_s,
      `${r.name}: the page's capture time ${viewer.captureTime} is the referee's`);
    const at = await scrubTo(page, referee.capture_time_s);
    result.capture_distance_m = at.capture;
    check(Math.abs(at.time - referee.capture_time_s) < 0.011,
      `${r.name}: scrubbed to t = ${at.time} s (capture ${referee.capture_time_s} s)`);
    // The page draws the replay records, whose positions are rounded to the header's quantum
    // on every axis (at most sqrt(3)/2 quantum off each), so a distance between two of them can
    // be off the drones' own by up to sqrt(3) quantum (1.7 mm): the referee judged the exact
    // states, the page may show up to that much more at the capture instant.
    const quantum = await replayQuantum(files.map((f) => path.join(folder, f)));
    const slack = Math.sqrt(3) * quantum;
    check(at.capture <= referee.r_capture_m + slack,
      `${r.name}: capture distance shown at the capture time ${at.captureText} <= r_c ` +
          `${referee.r_capture_m} m (+ ${(1000 * slack).toFixed(2)} mm of the replay's rounding)`);
    if (fs.existsSync(path.join(folder, `drone_${referee.num_pursuers}.csv`))) {
      const csv = csvCaptureDistance(folder, referee, referee.capture_time_s);
      result.csv_capture_distance_m = csv;
      check(Math.abs(csv - at.capture) < 0.05,
        `${r.name}: the drones' CSV logs give ${csv.toFixed(3)} m at that time`);
    }
    const shot = path.join(out, `${r.name}_capture.png`);
    await page.screenshot({ path: shot });
    check(fs.statSync(shot).size > 20000, `${r.name}: screenshot at the capture moment: ${shot}`);
    await page.select('#camera', 'evader');
    await frames(page);
    const close = path.join(out, `${r.name}_capture_close.png`);
    await page.screenshot({ path: close });
    check(fs.statSync(close).size > 20000, `${r.name}: and following the evader: ${close}`);
    await page.select('#camera', 'box');
    // The evader's region as pursuer 0 built it (its record keeps it), then its own again.
    const faces = () => page.$eval('#evader-view', (e) => Number(e.dataset.faces));
    const own = await faces();
    await page.select('#evader-view', '0');
    await frames(page);
    const seen = await faces();
    check(own > 0 && seen > 0, `${r.name}: the evader's region at the capture: its own ${own} ` +
        `faces, as drone 0 built it ${seen}`);
    await page.select('#evader-view', 'own');
    const early = await scrubTo(page, Math.min(referee.capture_time_s / 2, 5));
    check(early.capture > referee.r_capture_m,
      `${r.name}: before the capture the distance shown is larger (${early.captureText})`);
  }

  // Play from the start: time advances at the chosen speed; pause stops it.
  await scrubTo(page, 0);
  await page.select('#speed', '2');
  await page.click('#play');
  await new Promise((resolve) => setTimeout(resolve, 1500));
  const played = await page.$eval('#time', (e) => Number(e.dataset.value));
  check(played > 0.5 && (await page.$eval('#play', (e) => e.textContent)) === 'pause',
    `${r.name}: play advances the time (${played.toFixed(2)} s after 1.5 s at 2x)`);
  await page.click('#play');
  const paused = await page.$eval('#time', (e) => Number(e.dataset.value));
  await new Promise((resolve) => setTimeout(resolve, 500));
  const still = await page.$eval('#time', (e) => Number(e.dataset.value));
  check(still === paused, `${r.name}: pause holds the time (${paused.toFixed(2)} s)`);
  await page.close();

  // The same page served over HTTP: python3 -m http.server, the only server it needs.
  const server = spawn('/usr/bin/python3', ['-m', 'http.server', '--bind', '127.0.0.1', '0',
    '-d', path.join(folder, 'view')], { stdio: ['ignore', 'pipe', 'pipe'] });
  try {
    const port = await new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error('http.server did not start')), 10000);
      server.stdout.on('data', (chunk) => {
        const m = /port (\d+)/.exec(String(chunk));
        if (m) { clearTimeout(timer); resolve(Number(m[1])); }
      });
    });
    const served = await openPage(browser, `http://127.0.0.1:${port}/`);
    check(served.viewer.ready && served.viewer.droneCount === files.length,
      `${r.name}: the page opens over python3 -m http.server too`);
    await served.page.close();
  } finally {
    server.kill('SIGTERM');
  }
}

async function checkMcap(r, result) {
  const folder = r.folder;
  const file = path.join(out, `${r.name}.mcap`);
  const ex = run(path.join(root, 'deploy/export-mcap.sh'), [folder, file]);
  if (!check(ex.status === 0, `${r.name}: deploy/export-mcap.sh: ${ex.stdout.trim()}${ex.stderr.trim()}`))
    return;
  const { McapIndexedReader } = await import(require.resolve('@mcap/core'));
  const fd = fs.openSync(file, 'r');
  try {
    const readable = {
      size: async () => BigInt(fs.fstatSync(fd).size),
      read: async (offset, size) => {
        const b = Buffer.alloc(Number(size));
        fs.readSync(fd, b, 0, Number(size), Number(offset));
        return new Uint8Array(b.buffer, b.byteOffset, b.byteLength);
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable });
    const topics = new Map();
    for (const [id, ch] of reader.channelsById)
      topics.set(ch.topic, { id, schema: reader.schemasById.get(ch.schemaId)?.name, count: 0 });
    const byId = new Map([...topics.values()].map((t) => [t.id, t]));
    const referee = JSON.parse(fs.readFileSync(path.join(folder, 'referee.json'), 'utf8'));
    let regionsWithFaces = 0;
    let shared = 0;
    for await (const m of reader.readMessages()) {
      const t = byId.get(m.channelId);
      t.count += 1;
      if (t.schema === 'foxglove.SceneUpdate' && /\/region$/.test(reader.channelsById.get(m.channelId).topic)) {
        const update = JSON.parse(new TextDecoder().decode(m.data));
        const region = update.entities.find((e) => e.id.endsWith('/region'));
        if (region && region.triangles[0].points.length >= 12) regionsWithFaces += 1;
        if (update.entities.some((e) => e.id.endsWith('/shared_face'))) shared += 1;
      }
    }
    result.mcap = Object.fromEntries([...topics].map(([k, v]) => [k, v.count]));
    result.mcap_bytes = fs.statSync(file).size;
    const expect = { '/map': 'foxglove.PointCloud', '/world': 'foxglove.SceneUpdate',
      '/tf': 'foxglove.FrameTransform', '/drones': 'foxglove.SceneUpdate',
      '/referee': 'sprr.RefereeSample', '/events': 'foxglove.Log' };
    for (const [topic, schema] of Object.entries(expect))
      check(topics.get(topic)?.schema === schema, `${r.name}: MCAP ${topic} is ${schema}`);
    const series = readCsv(path.join(folder, 'referee.csv'));
    check(topics.get('/referee')?.count === series.length,
      `${r.name}: MCAP /referee holds every referee.csv row (${series.length})`);
    // Per drone: the poses against the drone's own state log when the run has one (launched
    // runs), else against its replay record.
    const { readReplay } = await import(path.join(viewerDir, 'src/replay.js'));
    let totalStates = 0;
    for (let id = 0; id <= referee.num_pursuers; ++id) {
      const pose = topics.get(`/drone_${id}/pose`);
      const region = topics.get(`/drone_${id}/region`);
      const replay = readReplay(new Uint8Array(fs.readFileSync(path.join(folder,
        `drone_${id}_replay.bin`))), `drone_${id}_replay.bin`);
      totalStates += replay.states.n;
      const csv = path.join(folder, `drone_${id}.csv`);
      const report = path.join(folder, `drone_${id}.json`);
      const states = fs.existsSync(csv) ? readCsv(csv).length : replay.states.n;
      const plans = fs.existsSync(report) ? JSON.parse(fs.readFileSync(report, 'utf8')).replans
        : replay.plans.length;
      const source = fs.existsSync(csv) ? 'its CSV log and report' : 'its replay record';
      check(pose?.schema === 'foxglove.PoseInFrame' && pose.count === states && states > 100,
        `${r.name}: MCAP /drone_${id}/pose holds its ${states} states (${source})`);
      check(region?.schema === 'foxglove.SceneUpdate' && region.count === plans && plans > 5,
        `${r.name}: MCAP /drone_${id}/region holds its ${plans} replans`);
    }
    check(topics.get('/tf')?.count === totalStates, `${r.name}: MCAP /tf: one frame per state`);
    const regions = [...topics].filter(([k]) => /\/region$/.test(k)).reduce((a, [, v]) => a + v.count, 0);
    check(regionsWithFaces === regions && shared > 0,
      `${r.name}: every region message draws its polytope (${regionsWithFaces}/${regions}), ` +
          `${shared} show a shared face`);
    check(Number(reader.statistics.messageCount) === [...topics.values()].reduce((a, v) => a + v.count, 0),
      `${r.name}: the MCAP statistics count every message read back`);
  } finally {
    fs.closeSync(fd);
  }
}

// Broken run folders: the page is refused by name (view.sh and export-mcap.sh exit 1, naming the
// file and what is wrong), except a last frame cut off by a killed writer, which is dropped.
function checkBadInput(good) {
  const copy = (name, change) => {
    const dir = path.join(out, 'bad', name);
    fs.mkdirSync(dir, { recursive: true });
    for (const f of fs.readdirSync(good)) {
      if (fs.statSync(path.join(good, f)).isFile()) fs.copyFileSync(path.join(good, f), path.join(dir, f));
    }
    change(dir);
    return dir;
  };
  const replay0 = (dir) => path.join(dir, 'drone_0_replay.bin');
  const cases = [
    { name: 'cut_off', status: 0, says: 'cut off at the end, last frame dropped: drone_0_replay.bin',
      change: (dir) => fs.truncateSync(replay0(dir), fs.statSync(replay0(dir)).size - 7) },
    { name: 'malformed_frame', status: 1, says: 'drone_0_replay.bin: frame at byte',
      change: (dir) => fs.appendFileSync(replay0(dir), Buffer.from([1, 3, 0, 0, 0, 9, 9, 9])) },
    { name: 'not_a_replay', status: 1, says: 'drone_0_replay.bin: not a replay file',
      change: (dir) => fs.writeFileSync(replay0(dir), 'x,y,z\n1,2,3\n') },
    { name: 'bad_referee', status: 1, says: 'referee.json: not JSON',
      change: (dir) => fs.writeFileSync(path.join(dir, 'referee.json'), '{"captured": tru') },
    { name: 'not_recorded', status: 1, says: 'the run was not recorded',
      change: (dir) => fs.readdirSync(dir).filter((f) => f.endsWith('_replay.bin'))
        .forEach((f) => fs.rmSync(path.join(dir, f))) },
  ];
  for (const c of cases) {
    const dir = copy(c.name, c.change);
    for (const script of ['view.sh', 'export-mcap.sh']) {
      const r = run(path.join(root, 'deploy', script), [dir], { env: { ...process.env,
        BUILD_DIR: path.resolve(bin, '..') } });
      const said = `${r.stdout}${r.stderr}`;
      check(r.status === c.status && said.includes(c.says) &&
            (c.status === 0 || said.includes(dir) || script === 'export-mcap.sh'),
      `bad input ${c.name}: ${script} exits ${r.status} and says ` +
          `"${said.split('\n').find((l) => l.includes(c.says)) ?? said.trim()}"`);
    }
  }
  const missing = run(path.join(root, 'deploy/view.sh'), [path.join(out, 'no_such_run')]);
  check(missing.status === 2 && missing.stderr.includes('no such run folder'),
    `bad input: view.sh on a missing folder exits 2 (${missing.stderr.trim()})`);
}

async function main() {
  if (!fs.existsSync(chromiumPath)) {
    console.error(`viewer_test: ${chromiumPath} is not installed (deploy/install-deps.sh installs chromium)`);
    process.exit(1);
  }
  const runs = makeRuns();
  const puppeteer = (await import(require.resolve('puppeteer-core'))).default;
  const browser = await puppeteer.launch({ executablePath: chromiumPath, headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] });
  const results = {};
  try {
    for (const r of runs) {
      results[r.name] = { folder: r.folder };
      await checkPage(browser, r, results[r.name]);
      await checkMcap(r, results[r.name]);
    }
  } finally {
    await browser.close();
  }
  if (kind === 'sim') checkBadInput(runs[0].folder);
  fs.writeFileSync(path.join(out, `${kind}_result.json`), `${JSON.stringify(results, null, 2)}\n`);
  console.log(failures === 0 ? 'viewer_test: all checks passed' : `viewer_test: ${failures} failed`);
  process.exit(failures === 0 ? 0 : 1);
}

main().catch((e) => {
  console.error(`viewer_test: ${e.stack ?? e}`);
  process.exit(1);
});
