// Shared helpers for the browser tests: a static file server on 127.0.0.1 and Debian's
// Chromium driven by playwright-core (a test tool's own browser download does not work here).
import http from 'node:http';
import { createRequire } from 'node:module';
import { readFile, mkdtemp } from 'node:fs/promises';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const webDir = path.resolve(here, '../../web');
const require = createRequire(path.join(webDir, 'package.json'));

const types = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.html': 'text/html', '.wasm': 'application/wasm',
  '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.png': 'image/png', '.jpg': 'image/jpeg', '.json': 'application/json' };

// Serves `routes` ({'/prefix/': '/abs/dir'}) plus `pages` ({'/x.html': 'html text'}) on 127.0.0.1.
export async function serve(routes, pages = {}) {
  const server = http.createServer(async (req, res) => {
    const url = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    if (pages[url] !== undefined) {
      res.writeHead(200, { 'content-type': 'text/html' });
      return res.end(pages[url]);
    }
    for (const [prefix, dir] of Object.entries(routes)) {
      if (!url.startsWith(prefix)) continue;
      const file = path.join(dir, url.slice(prefix.length));
      if (!file.startsWith(dir)) break;
      try {
        const body = await readFile(file);
        res.writeHead(200, { 'content-type': types[path.extname(file)] ?? 'application/octet-stream' });
        return res.end(body);
      } catch { break; }
    }
    res.writeHead(404);
    res.end('not found');
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  return { server, base: `http://127.0.0.1:${server.address().port}` };
}

export async function launch({ webgl = false } = {}) {
  const { chromium } = require('playwright-core');
  const args = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'];
  if (webgl) args.push('--use-angle=swiftshader', '--enable-unsafe-swiftshader');
  const userDataDir = await mkdtemp(path.join(os.tmpdir(), 'veneer-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args,
  });
  return context;
}
