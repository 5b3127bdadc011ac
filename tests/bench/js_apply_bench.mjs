// The browser client's numbers in headless Chromium (not a ctest): split apply rate (refine and
// coarsen of the decoded record into the preallocated buffers), batch decode rate, and bytes to
// first render (manifest + base) against the full GLB, per model, one line per case.
// usage: node tests/bench/js_apply_bench.mjs --veneer build/cli/veneer [--store DIR] MODEL...
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { launch, webDir } from '../js/browser.mjs';
import { buildStore, serveStore } from '../js/veneer_server.mjs';

const args = process.argv.slice(2);
const take = (k, d) => { const i = args.indexOf(k); if (i < 0) return d; const v = args[i + 1]; args.splice(i, 2); return v; };
const veneer = take('--veneer', 'build/cli/veneer');
const store = take('--store', fs.mkdtempSync(path.join(os.tmpdir(), 'veneer-js-bench-')));
const models = args.length ? args.map((a) => path.resolve(a)) : ['sofa_03/sofa_03_1k.gltf', 'painted_wooden_stool/painted_wooden_stool_1k.gltf']
  .map((m) => path.resolve(path.dirname(new URL(import.meta.url).pathname), '../data/models', m));
const entries = buildStore(veneer, store, models);
const server = await serveStore(veneer, store, webDir);
const context = await launch({ webgl: true });
try {
  const page = await context.newPage();
  page.on('pageerror', (e) => console.log('page error: ' + e));
  await page.goto(`${server.base}/web/index.html?bench#/`); // the import map; the catalogue is harmless
  await page.waitForFunction(() => window.viewer !== undefined, null, { timeout: 60000 });
  for (const e of entries) {
    const r = await page.evaluate(async (id) => {
      const { VeneerModel } = await import('/web/veneer-client.mjs');
      const m = new VeneerModel(`/v1/models/${id}`);
      const t0 = performance.now();
      await m.load();
      const tBase = performance.now() - t0, firstBytes = m.bytes;
      const images = m.manifest.gltf.images.reduce((s, im) => s + (im.bytes || 0), 0);
      // what the first textured frames need: each image's preview where it has one
      const previewOf = new Map((m.manifest.previews || []).map((p) => [p.image, p.bytes]));
      const firstImages = m.manifest.gltf.images.reduce((s, im, i) => s + (previewOf.has(i) ? previewOf.get(i) : im.bytes || 0), 0);
      await m.texturesReady;
      const tTextured = performance.now() - t0;
      const td = performance.now();
      await m.fetchBatches(m.manifest.batches.length);
      const tFetchDecode = performance.now() - td;
      // decode only, from bytes at hand
      const raw = await Promise.all(m.manifest.batches.map(async (b) => new Uint8Array(await (await fetch(`/v1/models/${id}/${b.url}`)).arrayBuffer())));
      const m2 = new VeneerModel(`/v1/models/${id}`);
      await m2.load();
      const tdec = performance.now();
      for (const b of raw) m2.decodeBatchBytes(b);
      const decodeMs = performance.now() - tdec;
      m2.dispose();
      const n = m.totalSplits;
      let refineMs = 0, coarsenMs = 0, reps = 0;
      const until = performance.now() + 2000;
      while (performance.now() < until || reps < 3) {
        let t = performance.now();
        m.setSplits(n);
        refineMs += performance.now() - t;
        t = performance.now();
        m.setSplits(0);
        coarsenMs += performance.now() - t;
        reps++;
      }
      // the longest the page waited for a turn while every batch was fetched and decoded (the
      // textures loaded first): with the default slices (decodeSliceMs 8), and with whole
      // batches at once (the decoder before)
      const stall = async (options) => {
        const s = new VeneerModel(`/v1/models/${id}`, options);
        await s.load();
        await s.texturesFull; // the images' own work is not the decoder's
        let last = performance.now(), worst = 0, running = true;
        const ch = new MessageChannel();
        ch.port1.onmessage = () => {
          const t = performance.now();
          worst = Math.max(worst, t - last);
          last = t;
          if (running) ch.port2.postMessage(0);
        };
        ch.port2.postMessage(0);
        await s.fetchBatches(s.manifest.batches.length);
        running = false;
        s.dispose();
        return worst;
      };
      await stall({}); // a first pass pays for what any first pass pays (up to 0.5 s on SheenChair)
      const stallWhole = await stall({ decodeSliceMs: Infinity }), stallSliced = await stall({});
      const glb = (await (await fetch(`/v1/models/${id}/lod.glb?level=full`)).arrayBuffer()).byteLength;
      const glbDraco = (await (await fetch(`/v1/models/${id}/lod.glb?level=full&draco=1`)).arrayBuffer()).byteLength;
      const all = m.bytes;
      m.dispose();
      return { splits: n, faces: m.manifest.full.faces, tBase, tTextured, firstBytes, images, firstImages, all, tFetchDecode, decodeMs, reps,
        refine: (n * reps) / (refineMs / 1000), coarsen: (n * reps) / (coarsenMs / 1000), glb, glbDraco, stallSliced, stallWhole };
    }, e.id);
    const name = path.basename(e.file).replace(/\.[a-z]+$/, '');
    const kb = (b) => (b / 1024).toFixed(1) + ' KB';
    console.log(`${name}: ${r.splits} splits, ${r.faces} faces | apply ${(r.refine / 1e6).toFixed(2)} M splits/s refine, ` +
      `${(r.coarsen / 1e6).toFixed(2)} M splits/s coarsen (${r.reps} reps) | decode ${((r.splits / r.decodeMs) * 1000 / 1e6).toFixed(2)} M splits/s ` +
      `(${r.decodeMs.toFixed(1)} ms) | first render after ${kb(r.firstBytes)} geometry (${(r.firstBytes / (r.glb - r.images) * 100).toFixed(1)}% of the GLB's geometry), ` +
      `${kb(r.firstBytes + r.firstImages)} with texture previews (full textures: ${kb(r.firstBytes + r.images)}), vs full GLB ${kb(r.glb)} ` +
      `(Draco GLB ${kb(r.glbDraco)}); all batches ${kb(r.all)} | base ready in ${r.tBase.toFixed(0)} ms, textured in ${r.tTextured.toFixed(0)} ms, ` +
      `all batches fetched+decoded in ${r.tFetchDecode.toFixed(0)} ms | longest wait for a turn meanwhile ${r.stallSliced.toFixed(1)} ms ` +
      `(whole batches at once: ${r.stallWhole.toFixed(1)} ms, ${(r.stallWhole / Math.max(r.stallSliced, 1e-3)).toFixed(1)}x)`);
  }
} finally {
  await context.close().catch(() => {});
  await server.stop();
}
