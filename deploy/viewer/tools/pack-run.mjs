// pack-run.mjs RUN_FOLDER OUT.js: packs the files a replay reads (referee.json, referee.csv,
// map_points.csv, drone_<K>_replay.bin) into one classic script, window.SPRR_RUN, which the page
// loads beside it, also from file://. Checks the run first, so that a broken folder is refused
// here, naming the file, rather than in the page.
import fs from 'node:fs';
import path from 'node:path';
import { cutOffNote, parseRun } from '../src/run.js';
import { readRunFiles } from './run-folder.js';

const [folder, out] = process.argv.slice(2);
if (!folder || !out) {
  console.error('usage: pack-run.mjs RUN_FOLDER OUT.js');
  process.exit(2);
}
try {
  const files = readRunFiles(folder);
  const run = parseRun(files);
  const packed = { folder: path.basename(path.resolve(folder)), files: {} };
  for (const [name, bytes] of Object.entries(files))
    packed.files[name] = Buffer.from(bytes).toString('base64');
  fs.writeFileSync(out, `window.SPRR_RUN = ${JSON.stringify(packed)};\n`);
  console.log(`packed ${run.drones.length} drones, ${run.tEnd.toFixed(1)} s${cutOffNote(run)}`);
} catch (e) {
  console.error(`pack-run: ${folder}: ${e.message}`);
  process.exit(1);
}
