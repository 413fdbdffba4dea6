// A run folder's replay files read from disk in Node: the same { name: Uint8Array } that the page
// gets from run-data.js, for parseRun (src/run.js).
import fs from 'node:fs';
import path from 'node:path';
import { isRunFile } from '../src/run.js';

export function readRunFiles(folder) {
  let names;
  try {
    names = fs.readdirSync(folder);
  } catch (e) {
    throw new Error(`${folder}: cannot read the run folder (${e.code ?? e.message})`);
  }
  const files = {};
  for (const name of names.filter(isRunFile).sort()) {
    files[name] = new Uint8Array(fs.readFileSync(path.join(folder, name)));
  }
  return files;
}
