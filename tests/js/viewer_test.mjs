// The showroom viewer and the browser client against a real `veneer serve`, in headless Chromium:
//  - the catalogue lists every model with a thumbnail;
//  - the model view shows the base, then refines to the full level without console errors;
//  - VeneerModel.hash() equals the C++ reference's (lod_hash) at the base, a middle level and
//    the full level, refining and coarsening;
//  - corrupt batches, and bases whose Draco block is not the encoder's, are refused with an Error;
//  - a model built again while open (its hashed base answers 404) is opened afresh;
//  - every format version's golden files (tests/data/golden) decode to the C++ reference's buffers;
//  - a screenshot at the full level matches the original GLB (GLTFLoader, lod.glb?level=full)
//    under the same camera within a small RMS, and the base-level screenshot differs more.
// usage: node viewer_test.mjs --veneer BIN --lod-hash BIN --out DIR MODEL...
import fs from 'node:fs';
import path from 'node:path';
import { launch, webDir } from './browser.mjs';
import { buildStore, serveStore, lodHash, readJson } from './veneer_server.mjs';

const args = process.argv.slice(2);
const opt = (k) => { const i = args.indexOf(k); if (i < 0) throw new Error(`missing ${k}`); const v = args[i + 1]; args.splice(i, 2); return v; };
const veneer = opt('--veneer'), lodHashTool = opt('--lod-hash'), out = path.resolve(opt('--out'));
const models = args.map((a) => path.resolve(a));
// thresholds (RGB RMS over 0..255, whole 800x600 frame)
const MAX_RMS_FULL_VS_ORIGINAL = Number(process.env.VIEWER_MAX_RMS ?? 3);
const MAX_RMS_FULL_VS_SOURCE = Number(process.env.VIEWER_MAX_RMS_SOURCE ?? 4); // the unquantized upload
const MIN_RMS_BASE_VS_FULL_FACTOR = 1.5; // base-vs-full must exceed this times full-vs-original
const MIN_RMS_BASE_VS_FULL = 0.5;

fs.rmSync(out, { recursive: true, force: true });
fs.mkdirSync(out, { recursive: true });
const store = path.join(out, 'store');
const entries = buildStore(veneer, store, models);
// the smallest model once more, built with --placement endpoint (its fine splits move no vertex:
// the decoder's "s stays" path on nearly every split)
const faces = (e) => readJson(path.join(e.dir, 'manifest.json')).full.faces;
const smallest = entries.reduce((a, b) => (faces(a) <= faces(b) ? a : b)).file;
for (const e of buildStore(veneer, store, [smallest], ['--placement', 'endpoint'])) entries.push({ ...e, tag: 'endpoint' });
if (entries[entries.length - 1].id === entries.find((e) => e.file === smallest).id) throw new Error('--placement endpoint built the same model id');
let failures = 0;
const fail = (m) => { console.log('FAIL ' + m); failures++; };

const server = await serveStore(veneer, store, webDir);
const context = await launch({ webgl: true });
const withTimeout = (p, ms, what) => Promise.race([p, new Promise((_, no) => setTimeout(() => no(new Error(`timeout: ${what} (${ms} ms)`)), ms))]);

try {
  const page = await context.newPage();
  await page.setViewportSize({ width: 800, height: 644 }); // the 3D view is 800 x 600 under the header
  const errors = [];
  page.on('pageerror', (e) => errors.push('pageerror: ' + String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push('console: ' + m.text()); });
  // the model files the page fetched, with their cache headers (FORMAT.md section 5, "Fetching")
  const fetched = [];
  page.on('response', (r) => {
    const u = new URL(r.url());
    const m = /^\/v1\/models\/([0-9a-f]{32})\/(base|batches\/[0-9]+|textures\/[^/]+)$/.exec(u.pathname);
    if (m) fetched.push({ id: m[1], file: m[2], search: u.search, status: r.status(), cache: r.headers()['cache-control'] || '' });
  });
  page.setDefaultTimeout(60000);
  // the uploaded source files (glTF + bin + textures) under /__source/, for the comparison
  const sourceDirs = Object.fromEntries(entries.map((e) => [path.basename(e.file), path.dirname(e.file)]));
  await page.route('**/__source/**', async (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.slice('/__source/'.length));
    const first = Object.keys(sourceDirs).find((f) => rel === f) ?? null;
    const dir = first ? sourceDirs[first] : Object.values(sourceDirs).find((d) => fs.existsSync(path.join(d, rel)));
    const file = dir ? path.join(dir, rel) : null;
    if (!file || !fs.existsSync(file)) return route.fulfill({ status: 404, body: 'no ' + rel });
    return route.fulfill({ status: 200, body: fs.readFileSync(file) });
  });

  // ---- catalogue
  await page.goto(`${server.base}/`);
  await page.waitForFunction(() => window.viewer && window.viewer.catalogueReady === true, null, { timeout: 120000 });
  const thumbs = await page.evaluate(() => [...document.querySelectorAll('.card img')].filter((i) => i.naturalWidth > 0).length);
  await page.screenshot({ path: path.join(out, 'catalogue.png') });
  console.log(`catalogue: ${thumbs} thumbnails for ${entries.length} models`);
  if (thumbs !== entries.length) fail(`catalogue shows ${thumbs} thumbnails, expected ${entries.length}`);
  // each card is named after the file it was built from
  const labels = await page.evaluate(() => [...document.querySelectorAll('.card b')].map((b) => b.textContent));
  for (const e of entries) {
    const stem = path.basename(e.file).replace(/\.[a-z]+$/, '');
    if (!labels.includes(stem)) fail(`catalogue cards ${JSON.stringify(labels)} do not name ${stem}`);
  }

  for (const e of entries) {
    const stem = path.basename(e.file).replace(/\.[a-z]+$/, ''), name = stem + (e.tag ? `-${e.tag}` : '');
    const manifest = readJson(path.join(e.dir, 'manifest.json'));
    const total = manifest.full.splits;
    const mid = Math.floor(total * 0.37) + 1; // not on a batch boundary
    const ref = Object.fromEntries(lodHash(lodHashTool, e.dir, [0, mid, total]).map((r) => [r.splits, r]));

    // twice: the first (cold) visit pays SwiftShader's shader compilation and the server's
    // compression of three.js; the second is what a returning visitor (or a real GPU) sees
    let baseInfo;
    for (const visit of ['cold', 'warm']) {
      await page.goto(`${server.base}/?auto=0&visit=${visit}#/model/${e.id}`);
      await page.waitForFunction(() => window.viewer.view && ['base', 'failed'].includes(window.viewer.view.state), null, { timeout: 120000 });
      baseInfo = await page.evaluate(() => ({ state: window.viewer.view.state, timing: window.viewer.view.timing,
        model: window.viewer.model && window.viewer.model.timing,
        bytes: window.viewer.model && window.viewer.model.bytes, nav: performance.now() }));
      if (baseInfo.state !== 'base') break;
      console.log(`${name}: ${visit} visit: first render ${baseInfo.timing.firstRender.toFixed(0)} ms after open, ` +
        `${baseInfo.nav.toFixed(0)} ms after navigation (manifest ${baseInfo.model.manifest.toFixed(0)} ms, ` +
        `base decoded ${baseInfo.model.base.toFixed(0)} ms, ${baseInfo.bytes} bytes)`);
    }
    if (baseInfo.state !== 'base') { fail(`${name}: the base did not load: ${errors.join('; ')}`); continue; }
    // the page is titled like its catalogue card: the stored name (the built file's), else the
    // first material's name, else the id
    const info = readJson(path.join(e.dir, 'info.json'));
    const label = info.name || (manifest.gltf.materials[0] && manifest.gltf.materials[0].name) || e.id;
    if (info.name !== stem) fail(`${name}: info.json names the model '${info.name}'`);
    const titled = await page.waitForFunction((l) => document.getElementById('title').textContent === l, label, { timeout: 10000 })
      .then(() => true, () => false);
    if (!titled) fail(`${name}: the page is titled '${await page.evaluate(() => document.getElementById('title').textContent)}', expected '${label}'`);
    const t0 = await withTimeout(page.evaluate(async () => {
      const v = window.viewer.view, m = v.model;
      const h0 = m.hash();
      const t = performance.now();
      await v.goTo(m.totalSplits);
      return { h0, full: performance.now() - v.timing.start, refine: performance.now() - t, bytes: m.bytes };
    }), 120000, 'refine to full');
    console.log(`${name}: full level ${t0.full.toFixed(0)} ms after open (fetch+decode+apply ${t0.refine.toFixed(0)} ms, ${t0.bytes} bytes)`);
    // every base and batch was fetched by its content hash, and answered as immutable
    const mine = fetched.filter((f) => f.id === e.id && f.status === 200 && !f.file.startsWith('textures/'));
    const hashes = new Map([['base', manifest.base.hash], ...manifest.batches.map((b) => [b.url, b.hash])]);
    const unhashed = mine.filter((f) => f.search !== `?h=${hashes.get(f.file)}` || !f.cache.includes('immutable'));
    const batchesSeen = new Set(mine.filter((f) => f.file.startsWith('batches/')).map((f) => f.file)).size;
    console.log(`${name}: ${mine.length} base and batch responses, ${batchesSeen} of ${manifest.batches.length} batches, ` +
      `${unhashed.length} not by hash or not immutable`);
    if (batchesSeen !== manifest.batches.length || unhashed.length)
      fail(`${name}: files fetched without their hash or not immutable: ${JSON.stringify(unhashed.slice(0, 3))}`);

    // hashes at several levels, refining and coarsening
    const order = [total, mid, 0, mid, total];
    const got = await page.evaluate(async (ks) => {
      const m = window.viewer.model, out = [];
      for (const k of ks) { m.setSplits(k); out.push(m.hash()); }
      return out;
    }, order);
    got.unshift(t0.h0);
    [0, ...order].forEach((k, i) => {
      const r = ref[k], g = got[i];
      const ok = r && g.splits === k && g.hash === r.hash && g.faces === r.faces && g.wedges === r.wedges;
      console.log(`${name}: splits ${String(k).padStart(5)}: JS ${g.hash} (index ${g.index}, vertex ${g.vertex}, ${g.faces} faces) ` +
        `C++ ${r.hash} (index ${r.index}, vertex ${r.vertex}, ${r.faces} faces)${ok ? '' : '  FAIL'}`);
      if (!ok) fail(`${name}: hash differs at ${k} splits`);
    });

    // batches decode in slices that give the page its turns (decodeSliceMs 0: one every 64
    // splits), the page never sees part of a batch, and the mesh comes out the same
    const sliced = await withTimeout(page.evaluate(async (id) => {
      const { VeneerModel } = await import('/web/veneer-client.mjs');
      const m = new VeneerModel(`/v1/models/${id}`, { decodeSliceMs: 0 });
      await m.load();
      const ends = new Set([0]);
      let end = 0, expected = 0; // a turn before every 65th, 129th, ... split of each batch
      for (const b of m.manifest.batches) ends.add(end += b.splits), expected += Math.floor(Math.max(b.splits - 1, 0) / 64);
      let turns = 0, partial = 0, running = true;
      const ch = new MessageChannel();
      ch.port1.onmessage = () => {
        turns++;
        if (!ends.has(m.decodedSplits)) partial++;
        if (running) ch.port2.postMessage(0);
      };
      ch.port2.postMessage(0);
      await m.fetchBatches(m.manifest.batches.length);
      running = false;
      m.setSplits(m.totalSplits);
      const out = { turns, partial, yields: m.decodeYields, expected, splits: m.decodedSplits, hash: m.hash() };
      m.dispose();
      return out;
    }, e.id), 120000, 'sliced decode');
    {
      const r = ref[total];
      const ok = sliced.splits === total && sliced.hash.hash === r.hash && sliced.partial === 0 &&
        sliced.yields === sliced.expected && (sliced.expected === 0 || sliced.turns >= sliced.yields / 2);
      console.log(`${name}: sliced decode: ${sliced.yields} turns given (${sliced.expected} expected) while decoding ${total} splits, ` +
        `the page ran ${sliced.turns} times and saw part of a batch ${sliced.partial} times, hash ${sliced.hash.hash}${ok ? '' : '  FAIL'}`);
      if (!ok) fail(`${name}: sliced decode (${JSON.stringify(sliced)})`);
    }

    // corrupt data is refused with an Error
    const refusals = await page.evaluate(async (id) => {
      const { VeneerModel } = await import('/web/veneer-client.mjs');
      const m = new VeneerModel(`/v1/models/${id}`);
      await m.load();
      const b0 = new Uint8Array(await (await fetch(`/v1/models/${id}/batches/0`)).arrayBuffer());
      const b1 = m.manifest.batches.length > 1 ? new Uint8Array(await (await fetch(`/v1/models/${id}/batches/1`)).arrayBuffer()) : null;
      const out = [];
      const attempt = (what, bytes) => {
        try { m.decodeBatchBytes(bytes); out.push(`${what}: accepted`); } catch (e) { out.push(`${what}: ${e.name}: ${e.message}`); }
      };
      attempt('truncated', b0.slice(0, b0.length - 3));
      if (b1) attempt('out of order', b1);
      const bad = b0.slice(); bad[0] = 0x58;
      attempt('bad magic', bad);
      const big = b0.slice(); new DataView(big.buffer).setUint32(24, 999999, true);
      attempt('wrong counts', big);
      // payload bytes flipped at random: a VeneerError or a clean decode, never another exception
      const { internal } = await import('/web/veneer-client.mjs');
      let refused = 0, decoded = 0, seed = 12345;
      const rand = () => ((seed = (Math.imul(seed, 1103515245) + 12345) >>> 0) / 4294967296);
      for (let i = 0; i < 300; i++) {
        const bytes = b0.slice();
        for (let f = 0; f < 1 + (i % 3); f++) bytes[32 + Math.floor(rand() * (bytes.length - 32))] ^= 1 + Math.floor(rand() * 255);
        const topo = new internal.Topology(m.header, m.baseMesh), rec = new internal.Record(m.header.stride);
        try { internal.decodeBatch(bytes, topo, rec); decoded++; } catch (err) {
          if (err.name !== 'VeneerError') { out.push(`flipped bytes: ${err.name}: ${err.message}`); break; }
          refused++;
        }
      }
      out.push(`VeneerError for ${refused} of 300 batches with flipped payload bytes (${decoded} decoded to other splits)`);
      // a Draco block that is not what the encoder writes never reaches Draco (which would size
      // its buffers by the counts it claims): edgebreaker instead of sequential, a count changed
      const base = new Uint8Array(await (await fetch(`/v1/models/${id}/base`)).arrayBuffer());
      const at = base.findIndex((_, i) => String.fromCharCode(...base.subarray(i, i + 5)) === 'DRACO');
      const baseAttempt = (what, change) => {
        const bytes = base.slice(); change(bytes);
        try { internal.parseBaseHeader(bytes); out.push(`base, ${what}: accepted`); } catch (e) { out.push(`base, ${what}: ${e.name}: ${e.message}`); }
      };
      internal.parseBaseHeader(base);
      baseAttempt('Draco edgebreaker', (b) => { b[at + 8] = 1; });
      baseAttempt('Draco face count', (b) => { b[at + 11] ^= 1; });
      m.dispose();
      return out;
    }, e.id);
    for (const r of refusals) {
      console.log(`${name}: corrupt batch, ${r}`);
      if (!/VeneerError/.test(r)) fail(`${name}: corrupt batch not refused: ${r}`);
    }

    // screenshots under one camera
    const shots = await withTimeout(page.evaluate(async ([total, sourceUrl]) => {
      const v = window.viewer.view, m = v.model;
      const grab = () => v.capture();
      // the previews: a model that keeps them (previewsOnly, as the catalogue's cards) shows
      // every texture whose image has one at 256 px or less, having fetched only those (and the
      // images without one); the viewer's model then has the full images in their place
      const textures = (model) => model.materials.flatMap((mat) => ['map', 'normalMap', 'roughnessMap', 'metalnessMap', 'aoMap', 'emissiveMap']
        .map((k) => mat[k]).filter((t) => t));
      const previewOf = new Map((m.manifest.previews || []).map((p) => [p.image, p]));
      const images = m.manifest.gltf.images;
      const { VeneerModel } = await import('/web/veneer-client.mjs');
      const pm = new VeneerModel(m.url, { previewsOnly: true });
      await pm.load();
      await pm.texturesReady;
      await pm.texturesFull;
      await pm.refineTo({ splits: total });
      const early = { count: previewOf.size, bytes: pm.textureBytes, textures: textures(pm).length,
        previewed: textures(pm).filter((t) => t.userData.preview && t.image.width <= 256 && t.image.height <= 256).length,
        full: pm.progress().texturesFull };
      v.scene.add(pm.object);
      m.object.visible = false;
      const previewShot = grab();
      v.scene.remove(pm.object);
      m.object.visible = true;
      pm.dispose();
      await m.texturesFull;
      m.setSplits(total);
      const late = { bytes: m.textureBytes, previewed: textures(m).filter((t) => t.userData.preview).length,
        large: textures(m).filter((t) => Math.max(t.image.width, t.image.height) > 256).length, full: m.progress().texturesFull,
        order: m.timing.textures > 0 && m.timing.textures <= m.timing.texturesFull };
      const previewBytes = [...previewOf.values()].reduce((a, p) => a + p.bytes, 0);
      const fullBytes = images.reduce((a, im) => a + im.bytes, 0);
      const unpreviewed = images.reduce((a, im, i) => a + (previewOf.has(i) ? 0 : im.bytes), 0);
      const full = grab();
      await v.showOriginal(true);
      const original = grab();
      await v.showOriginal(true, sourceUrl);
      const source = grab();
      await v.showOriginal(false);
      m.setSplits(0);
      const base = grab();
      m.setSplits(total);
      v.paused = false;
      const load = (url) => new Promise((ok, no) => { const i = new Image(); i.onload = () => ok(i); i.onerror = no; i.src = url; });
      const pixels = async (url) => {
        const img = await load(url);
        const c = document.createElement('canvas');
        c.width = img.width; c.height = img.height;
        const g = c.getContext('2d');
        g.drawImage(img, 0, 0);
        return g.getImageData(0, 0, c.width, c.height).data;
      };
      const [pf, po, pb, ps, pp] = await Promise.all([pixels(full), pixels(original), pixels(base), pixels(source), pixels(previewShot)]);
      const rms = (a, b) => { let s = 0, n = 0; for (let i = 0; i < a.length; i += 4) for (let k = 0; k < 3; k++) { const d = a[i + k] - b[i + k]; s += d * d; n++; } return Math.sqrt(s / n); };
      // the model must cover part of the frame (not an empty background)
      const bg = [pf[0], pf[1], pf[2]];
      let covered = 0;
      for (let i = 0; i < pf.length; i += 4) if (Math.abs(pf[i] - bg[0]) + Math.abs(pf[i + 1] - bg[1]) + Math.abs(pf[i + 2] - bg[2]) > 30) covered++;
      return { full, original, base, source, preview: previewShot, previewVsFull: rms(pp, pf), early, late, previewBytes, fullBytes, unpreviewed,
        fullVsSource: rms(pf, ps), baseVsSource: rms(pb, ps), width: v.canvas.width, height: v.canvas.height, fullVsOriginal: rms(pf, po), baseVsFull: rms(pb, pf),
        baseVsOriginal: rms(pb, po), covered: covered / (pf.length / 4) };
    }, [total, `/__source/${encodeURIComponent(path.basename(e.file))}`]), 120000, 'screenshots');
    {
      const { early, late } = shots;
      console.log(`${name}: texture previews: ${early.count} images, ${early.previewed} of ${early.textures} textures first shown as ` +
        `previews after ${early.bytes} texture bytes (previews ${shots.previewBytes} + images without one ${shots.unpreviewed}); the viewer's ` +
        `model fetched ${late.bytes} (+ full images ${shots.fullBytes}), ${late.large} textures over 256 px; RMS previews vs full ${shots.previewVsFull.toFixed(3)}`);
      if (early.count === 0) fail(`${name}: the manifest lists no texture previews`);
      if (early.previewed === 0) fail(`${name}: a model that keeps its previews did not show them`);
      if (early.bytes !== shots.previewBytes + shots.unpreviewed) fail(`${name}: ${early.bytes} texture bytes before the full images, expected ${shots.previewBytes + shots.unpreviewed}`);
      if (late.previewed !== 0 || late.large === 0 || !late.full || !late.order) fail(`${name}: the full images did not replace the previews`);
      if (late.bytes !== shots.previewBytes + shots.fullBytes) fail(`${name}: ${late.bytes} texture bytes in all, expected ${shots.previewBytes + shots.fullBytes}`);
      if (!(shots.previewVsFull < 10)) fail(`${name}: the previews look nothing like the full textures (RMS ${shots.previewVsFull.toFixed(3)})`);
    }
    for (const k of ['full', 'original', 'source', 'base', 'preview'])
      fs.writeFileSync(path.join(out, `${name}_${k}.png`), Buffer.from(shots[k].split(',')[1], 'base64'));
    console.log(`${name}: ${shots.width}x${shots.height}, model covers ${(shots.covered * 100).toFixed(1)}% of the frame; RMS full vs original ` +
      `${shots.fullVsOriginal.toFixed(3)}, base vs full ${shots.baseVsFull.toFixed(3)}, base vs original ${shots.baseVsOriginal.toFixed(3)}`);
    console.log(`${name}: RMS full vs source file ${shots.fullVsSource.toFixed(3)}, base vs source file ${shots.baseVsSource.toFixed(3)}`);
    if (!(shots.fullVsSource <= MAX_RMS_FULL_VS_SOURCE)) fail(`${name}: full level vs source file RMS ${shots.fullVsSource.toFixed(3)} > ${MAX_RMS_FULL_VS_SOURCE}`);
    if (!(shots.baseVsSource >= MIN_RMS_BASE_VS_FULL_FACTOR * shots.fullVsSource))
      fail(`${name}: the base level is as close to the source file as the full level`);
    if (shots.covered < 0.05) fail(`${name}: the model covers only ${(shots.covered * 100).toFixed(1)}% of the frame`);
    if (!(shots.fullVsOriginal <= MAX_RMS_FULL_VS_ORIGINAL)) fail(`${name}: full level vs original RMS ${shots.fullVsOriginal.toFixed(3)} > ${MAX_RMS_FULL_VS_ORIGINAL}`);
    if (!(shots.baseVsFull >= Math.max(MIN_RMS_BASE_VS_FULL, MIN_RMS_BASE_VS_FULL_FACTOR * shots.fullVsOriginal)))
      fail(`${name}: the base level looks too much like the full level (RMS ${shots.baseVsFull.toFixed(3)})`);
    await page.screenshot({ path: path.join(out, `${name}_page.png`) });

    // auto mode: refines until the error is under the budget, and further when the camera comes closer
    await page.goto(`${server.base}/?budget=2#/model/${e.id}`);
    await page.waitForFunction(() => { const v = window.viewer.view, m = v && v.model;
      return m && m.rec && !m._pending && m.applied > 0 && (m.applied === m.totalSplits || m.errorPixels(v.camera, v.renderer.domElement.height) <= 2); },
    null, { timeout: 60000 });
    const far = await page.evaluate(() => { const v = window.viewer.view, m = v.model;
      return { splits: m.applied, px: m.errorPixels(v.camera, v.renderer.domElement.height) }; });
    await page.evaluate(() => { const v = window.viewer.view; v.camera.position.lerp(v.controls.target, 0.6); });
    await page.waitForFunction((k) => { const v = window.viewer.view, m = v.model;
      return !m._pending && (m.applied === m.totalSplits || (m.applied > k && m.errorPixels(v.camera, v.renderer.domElement.height) <= 2)); },
    far.splits, { timeout: 60000 });
    const near = await page.evaluate(() => { const v = window.viewer.view, m = v.model;
      return { splits: m.applied, px: m.errorPixels(v.camera, v.renderer.domElement.height), total: m.totalSplits }; });
    console.log(`${name}: auto (2 px): ${far.splits} splits at ${far.px.toFixed(2)} px; closer: ${near.splits} / ${near.total} splits at ${near.px.toFixed(2)} px`);
    if (!(near.splits > far.splits || near.splits === near.total)) fail(`${name}: auto mode did not refine when the camera came closer`);
  }

  // ---- a model built again while it is open: its hashed base answers 404 once (as after a
  // delete and a new upload under a newer Veneer); the viewer opens it afresh and shows it
  {
    const e = entries[0];
    let refused = 0, manifests = 0;
    const pattern = `**/v1/models/${e.id}**`;
    const handler = (route) => {
      const u = new URL(route.request().url());
      if (u.pathname === `/v1/models/${e.id}/base` && u.searchParams.has('h') && refused === 0) {
        refused++;
        return route.fulfill({ status: 404, contentType: 'application/json', body: '{"code": "not_found", "message": "rebuilt"}' });
      }
      if (u.pathname === `/v1/models/${e.id}`) manifests++;
      return route.continue();
    };
    await page.route(pattern, handler);
    const errorsBefore = errors.length;
    await page.goto(`${server.base}/?auto=0&visit=rebuilt#/model/${e.id}`);
    await page.waitForFunction(() => window.viewer.view && ['base', 'failed'].includes(window.viewer.view.state), null, { timeout: 120000 });
    const st = await page.evaluate(() => ({ state: window.viewer.view.state, reopens: window.viewer.view.reopens || 0,
      error: document.getElementById('error').style.display, faces: window.viewer.model && window.viewer.model.F }));
    await page.unroute(pattern, handler);
    // the refused request is the one console error this visit may log
    const logged = errors.splice(errorsBefore);
    const others = logged.filter((m) => !/status of 404/.test(m));
    errors.push(...others);
    if (logged.length - others.length > 1) fail(`rebuilt while open: ${logged.length - others.length} requests refused`);
    console.log(`rebuilt while open: base refused ${refused}x, manifest fetched ${manifests}x, reopened ${st.reopens}x, ` +
      `state ${st.state}, ${st.faces} faces, error shown: ${st.error === 'block'}`);
    if (st.state !== 'base' || st.reopens !== 1 || refused !== 1 || manifests !== 2 || st.error === 'block')
      fail(`a model built again while open is not opened afresh: ${JSON.stringify(st)}`);
  }

  // ---- every format version's golden files (tests/data/golden): the browser client reads the
  // same bytes to the same buffers as the C++ reference, at the base, a middle level and the full
  // level (a client must keep reading what a server stored under an older version); the fan
  // disk's (3.0) end with a split at a vertex of valence ~100, past the coders' short-list paths
  const goldenDir = path.resolve(path.dirname(new URL(import.meta.url).pathname), '../data/golden');
  const goldenFiles = {}; // URL path -> file
  const goldenSets = [['grid', 'v1.0'], ['grid', 'v2.0'], ['grid', 'v3.0'], ['grid', 'v3.1'], ['grid', 'v4.0'], ['grid', 'v4.1'], ['fan', 'v3.0'], ['fan', 'v3.1'], ['fan', 'v4.0'], ['fan', 'v4.1']];
  for (const [set, v] of goldenSets) {
    const version = `${set}-${v}`;
    const dir = path.join(out, `golden-${version}`);
    fs.mkdirSync(path.join(dir, 'batches'), { recursive: true });
    const src = (suffix) => path.join(goldenDir, `${version}.${suffix}`);
    fs.copyFileSync(src('base'), path.join(dir, 'base'));
    goldenFiles[`/__golden/${version}`] = src('manifest.json');
    goldenFiles[`/__golden/${version}/base`] = src('base');
    for (let k = 0; fs.existsSync(src(`batch${k}`)); k++) {
      fs.copyFileSync(src(`batch${k}`), path.join(dir, 'batches', String(k)));
      goldenFiles[`/__golden/${version}/batches/${k}`] = src(`batch${k}`);
    }
    const total = readJson(src('manifest.json')).full.splits, ks = [0, Math.floor(total / 2), total];
    const ref = lodHash(lodHashTool, dir, ks);
    if (set === goldenSets[0][0] && v === goldenSets[0][1]) {
      await page.route('**/__golden/**', (route) => {
        const at = new URL(route.request().url()).pathname;
        // the grid's checker texture is not among the golden files; any PNG stands in (the
        // hashes cover the buffers, not the images)
        const file = goldenFiles[at] ?? (/^\/__golden\/[^/]+\/textures\/0\.png$/.test(at) ? path.join(goldenDir, 'render-tiny-v1.png') : null);
        return file ? route.fulfill({ status: 200, body: fs.readFileSync(file) }) : route.fulfill({ status: 404, body: 'no such file' });
      });
    }
    const got = await page.evaluate(async ([url, ks]) => {
      const { VeneerModel } = await import('/web/veneer-client.mjs');
      const m = new VeneerModel(url);
      await m.load();
      const out = [];
      for (const k of ks) { await m.refineTo({ splits: k }); out.push(m.hash()); }
      m.dispose();
      return out;
    }, [`/__golden/${version}`, ks]);
    ks.forEach((k, i) => {
      const r = ref[i], g = got[i];
      const ok = g.splits === k && r.splits === k && g.hash === r.hash && g.faces === r.faces;
      console.log(`golden ${version}: splits ${String(k).padStart(4)}: JS ${g.hash} (${g.faces} faces) C++ ${r.hash} (${r.faces} faces)${ok ? '' : '  FAIL'}`);
      if (!ok) fail(`golden ${version}: the browser client's buffers differ from the C++ reference at ${k} splits`);
    });
  }
  if (errors.length) fail(`console errors: ${errors.join('; ')}`);
} catch (e) {
  fail(String(e && e.stack ? e.stack : e));
} finally {
  await context.close().catch(() => {});
  await server.stop();
}
console.log(failures ? `${failures} failures` : 'viewer test passed');
process.exit(failures ? 1 : 0);
