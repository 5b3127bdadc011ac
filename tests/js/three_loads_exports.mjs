// Loads GLB files with three.js's GLTFLoader (and DRACOLoader) in headless Chromium and checks
// each has the expected number of triangles and its textures decoded.
// usage: node three_loads_exports.mjs FILE=TRIANGLES...
import path from 'node:path';
import { serve, launch, webDir } from './browser.mjs';

const cases = process.argv.slice(2).map((a) => {
  const i = a.lastIndexOf('=');
  return { file: path.resolve(a.slice(0, i)), triangles: Number(a.slice(i + 1)) };
});
const page_html = `<!doctype html><script type="importmap">{"imports":{"three":"/three/build/three.module.js",
"three/addons/":"/three/examples/jsm/"}}</script>
<script type="module">
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
const draco = new DRACOLoader();
draco.setDecoderPath('/three/examples/jsm/libs/draco/');
const loader = new GLTFLoader();
loader.setDRACOLoader(draco);
window.load = async (url) => {
  const gltf = await loader.loadAsync(url);
  let triangles = 0, textures = 0, decoded = 0;
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const g = o.geometry;
    triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
    for (const m of [o.material].flat())
      for (const k of ['map', 'normalMap', 'roughnessMap', 'aoMap']) if (m[k]) { textures++; if (m[k].image && m[k].image.width > 0) decoded++; }
  });
  return { triangles, textures, decoded };
};
window.ready = true;
</script>`;

const dirs = {};
cases.forEach((c, i) => { dirs[`/f${i}/`] = path.dirname(c.file); });
const { server, base } = await serve({ '/three/': path.join(webDir, 'node_modules/three'), ...dirs }, { '/index.html': page_html });
const context = await launch();
let failed = 0;
try {
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${base}/index.html`);
  await page.waitForFunction(() => window.ready === true, null, { timeout: 30000 });
  for (const [i, c] of cases.entries()) {
    const url = `/f${i}/${path.basename(c.file)}`;
    let r;
    try {
      r = await page.evaluate((u) => window.load(u), url);
    } catch (e) {
      console.log(`${c.file}: three.js failed to load it: ${String(e).split('\n')[0]}`);
      failed++;
      continue;
    }
    const ok = r.triangles === c.triangles && r.decoded === r.textures;
    console.log(`${c.file}: ${r.triangles} triangles (expected ${c.triangles}), ${r.decoded}/${r.textures} textures decoded${ok ? '' : '  FAIL'}`);
    if (!ok) failed++;
  }
  if (errors.length) { console.log('page errors:', errors.join('; ')); failed++; }
} finally {
  await context.close();
  server.close();
}
process.exit(failed ? 1 : 0);
