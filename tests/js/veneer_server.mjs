// Runs the real service for browser tests and benches: `veneer build` into a store, then
// `veneer serve --port 0` on 127.0.0.1, parsing the URL it prints.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

// Builds `models` into `store`; returns [{file, id, dir}] in order.
export function buildStore(veneer, store, models, extra = []) {
  const r = spawnSync(veneer, ['build', ...models, '--store', store, ...extra], { encoding: 'utf8', timeout: 300000 });
  if (r.status !== 0) throw new Error(`veneer build failed (${r.status}): ${r.stderr}${r.stdout}`);
  const out = [];
  for (const file of models) {
    const line = (r.stdout + r.stderr).split('\n').find((l) => l.includes(file) && /^(built|skipped)\s+[0-9a-f]{32}/.test(l));
    if (!line) throw new Error(`veneer build printed no id for ${file}:\n${r.stdout}`);
    const id = line.match(/[0-9a-f]{32}/)[0];
    out.push({ file, id, dir: path.join(store, 'models', id) });
  }
  return out;
}

// Starts `veneer serve`; resolves to {base, stop()} once it prints its URL (timeout in ms).
// Chromium keeps up to 6 keep-alive connections per origin (and each worker its own), and the
// server's HTTP pool holds a thread per open connection until its keep-alive timeout, so with the
// default 8 threads a page waits seconds for a free one: the tests run with more threads.
export function serveStore(veneer, store, web, timeout = 30000, threads = 32) {
  return new Promise((resolve, reject) => {
    const log = process.env.VENEER_SERVE_LOG; // a file for the request log (default: none)
    const child = spawn(veneer, ['serve', '--store', store, '--web', web, '--port', '0', '--host', '127.0.0.1', '--threads', String(threads),
      ...(log ? [] : ['--quiet'])], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    if (log) child.stderr.pipe(fs.createWriteStream(log));
    const timer = setTimeout(() => { child.kill('SIGKILL'); reject(new Error(`veneer serve printed no URL in ${timeout} ms: ${out}${err}`)); }, timeout);
    child.stderr.on('data', (d) => { err += d; });
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/at (http:\/\/[0-9.]+:\d+)\//);
      if (m) {
        clearTimeout(timer);
        const stop = () => new Promise((ok) => {
          if (child.exitCode !== null) return ok();
          const kill = setTimeout(() => child.kill('SIGKILL'), 5000);
          child.once('exit', () => { clearTimeout(kill); ok(); });
          child.kill('SIGTERM');
        });
        resolve({ base: m[1], stop, child });
      }
    });
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`veneer serve exited (${code}): ${err}`)); });
  });
}

export function lodHash(tool, dir, ks) {
  const r = spawnSync(tool, [dir, ...ks.map(String)], { encoding: 'utf8', timeout: 120000 });
  if (r.status !== 0) throw new Error(`lod_hash failed: ${r.stderr}`);
  return r.stdout.trim().split('\n').map((l) => JSON.parse(l));
}

export const readJson = (p) => JSON.parse(fs.readFileSync(p, 'utf8'));
