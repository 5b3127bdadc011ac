// The showroom viewer at / : a catalogue of the store's models (GET /v1/models) with thumbnails
// rendered from each model's base, and a model view (#/model/<id>) with orbit controls, a HUD
// (faces, bytes, error in pixels, fps, times), a slider that scrubs through the splits (refining
// and coarsening in place), and a toggle to the full-resolution original (lod.glb?level=full,
// GLTFLoader). Tests drive it through window.viewer.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { RoomEnvironment } from 'three/addons/environments/RoomEnvironment.js';
import { VeneerModel } from './veneer-client.mjs';

const $ = (id) => document.getElementById(id);
const fmtBytes = (n) => (n >= 1 << 20 ? (n / (1 << 20)).toFixed(2) + ' MB' : (n / 1024).toFixed(1) + ' KB');

function showError(e) {
  console.error(e);
  const el = $('error');
  el.textContent = String(e && e.message ? e.message : e);
  el.style.display = 'block';
}

function makeRenderer(canvas, preserve = false) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: preserve });
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  renderer.toneMapping = THREE.NeutralToneMapping;
  return renderer;
}

// Lights only by default: an image-based environment (RoomEnvironment through PMREM, ?env=1)
// looks richer but costs seconds on software WebGL (SwiftShader) before the first frame.
const useEnvironment = new URLSearchParams(location.search).get('env') === '1';
function makeScene(renderer) {
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe8e4df);
  if (useEnvironment) {
    const pmrem = new THREE.PMREMGenerator(renderer);
    scene.environment = pmrem.fromScene(new RoomEnvironment(), 0.04).texture;
    pmrem.dispose();
  } else {
    scene.add(new THREE.HemisphereLight(0xfff8f0, 0x8a8178, 2.2));
    const fill = new THREE.DirectionalLight(0xffffff, 0.8);
    fill.position.set(-3, 2, -2);
    scene.add(fill);
  }
  const sun = new THREE.DirectionalLight(0xffffff, useEnvironment ? 1.2 : 2.0);
  sun.position.set(2, 4, 3);
  scene.add(sun);
  return scene;
}

// Puts the camera at a three-quarter view that frames `sphere`.
function frame(camera, sphere, controls) {
  const r = Math.max(sphere.radius, 1e-3);
  const fov = THREE.MathUtils.degToRad(camera.fov) / 2;
  const dist = r / Math.sin(Math.min(fov, Math.atan(Math.tan(fov) * camera.aspect))) * 1.0;
  const dir = new THREE.Vector3(0.9, 0.55, 1.2).normalize();
  camera.position.copy(sphere.center).addScaledVector(dir, dist);
  camera.near = dist / 100;
  camera.far = dist * 10;
  camera.updateProjectionMatrix();
  camera.lookAt(sphere.center);
  if (controls) {
    controls.target.copy(sphere.center);
    controls.update();
  }
}

// ---------------------------------------------------------------- catalogue

let thumbRenderer = null;
async function thumbnail(id) {
  if (!thumbRenderer) {
    const canvas = document.createElement('canvas');
    canvas.width = 320;
    canvas.height = 240;
    thumbRenderer = makeRenderer(canvas, true);
    thumbRenderer.setSize(320, 240, false);
    thumbRenderer.scene = makeScene(thumbRenderer);
  }
  const model = new VeneerModel(`/v1/models/${id}`, { previewsOnly: true }); // a 320x240 card needs no more
  await model.load();
  await Promise.race([model.texturesReady, new Promise((ok) => setTimeout(ok, 10000))]);
  const scene = thumbRenderer.scene;
  scene.add(model.object);
  const camera = new THREE.PerspectiveCamera(35, 4 / 3);
  frame(camera, model.bounds.getBoundingSphere(new THREE.Sphere()));
  camera.updateMatrixWorld();
  // refined until its error is under a pixel of the thumbnail (usually a few batches)
  await model.refineTo({ pixels: 1, camera, height: 240 });
  thumbRenderer.render(scene, camera);
  const url = thumbRenderer.domElement.toDataURL('image/png');
  scene.remove(model.object);
  model.dispose();
  return { url, model };
}

async function showCatalogue() {
  $('view').style.display = 'none';
  $('catalogue').style.display = '';
  $('title').textContent = '';
  const res = await fetch('/v1/models?per_page=1000');
  if (!res.ok) throw new Error(`GET /v1/models: HTTP ${res.status}`);
  const { models } = await res.json();
  const grid = $('catalogue');
  grid.textContent = '';
  if (!models.length) grid.textContent = 'The store has no models yet (veneer build FILES --store DIR).';
  const cards = models.map((m) => {
    const a = document.createElement('a');
    a.className = 'card';
    a.href = `#/model/${m.id}`;
    a.dataset.id = m.id;
    a.innerHTML = `<div class="ph"></div><div class="meta"><b></b>${Number.isFinite(m.faces) ? m.faces : '?'} faces, ${Number.isFinite(m.batches) ? m.batches : '?'} batches</div>`;
    a.querySelector('b').textContent = m.name || m.id; // a name is the uploader's text: never markup
    grid.appendChild(a);
    return { a, m };
  });
  // thumbnails one at a time (each fetches its base and textures)
  for (const { a, m } of cards) {
    try {
      const { url, model } = await thumbnail(m.id);
      const img = new Image();
      img.src = url;
      img.alt = m.id;
      a.firstChild.replaceWith(img);
      a.querySelector('b').textContent = m.name || modelLabel(model.manifest, m.id);
      a.title = m.id;
    } catch (e) {
      a.querySelector('.ph').textContent = 'no thumbnail: ' + e.message;
    }
  }
  window.viewer.catalogueReady = true;
}

// What a person calls a model without a stored name (one built before names were kept): its first
// material's name (furniture exports often name it after the piece), else its id.
function modelLabel(manifest, id) {
  const materials = (manifest && manifest.gltf && manifest.gltf.materials) || [];
  return (materials[0] && materials[0].name) || id;
}

// ---------------------------------------------------------------- model view

class View {
  constructor() {
    this.canvas = $('canvas');
    this.renderer = makeRenderer(this.canvas, true);
    this.scene = makeScene(this.renderer);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = true;
    this.model = null;
    this.reopens = 0; // models opened afresh after a rebuild (open)
    this.originals = new Map();
    this.showingOriginal = false;
    this.paused = false;
    this.frames = 0;
    this.fps = 0;
    this.fpsT = performance.now();
    this.timing = {};
    this.state = 'idle';
    $('level').addEventListener('input', () => {
      $('auto').checked = false;
      this.goTo(Number($('level').value));
    });
    $('original').addEventListener('change', () => this.showOriginal($('original').checked).catch(showError));
    $('budget').addEventListener('change', () => { if (this.model) this.model.options.errorPixels = Number($('budget').value) || 1; });
    new ResizeObserver(() => this.resize()).observe(this.canvas);
    const loop = () => {
      requestAnimationFrame(loop);
      if (!this.paused) this.tick();
    };
    requestAnimationFrame(loop);
  }

  resize() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setPixelRatio(1);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  // Opens model `id`. A model built again while it is open (its files' hashes no longer answer,
  // error.stale) is opened afresh, once per open.
  async open(id, reopened = false) {
    this.close();
    this.state = 'loading';
    this.timing = { start: performance.now() };
    const model = new VeneerModel(`/v1/models/${id}`, { errorPixels: Number($('budget').value) || 1 });
    this.model = model;
    const reopen = (e) => {
      if (!e.stale || reopened || this.model !== model) return false;
      this.reopens++;
      this.open(id, true).catch((err) => { showError(err); this.state = 'failed'; });
      return true;
    };
    model.addEventListener('error', (e) => { if (!reopen(e.detail.error)) showError(e.detail.error); });
    try {
      await model.load();
    } catch (e) {
      if (reopen(e)) return;
      throw e;
    }
    if (this.model !== model) return;
    $('title').textContent = modelLabel(model.manifest, id);
    $('title').title = id;
    // the store's name for it (its file name), when it has one
    fetch(`/v1/models/${id}/info`).then((r) => (r.ok ? r.json() : null)).then((info) => {
      if (info && typeof info.name === 'string' && info.name && this.model === model) $('title').textContent = info.name;
    }).catch(() => {});
    $('level').max = String(model.totalSplits);
    $('level').value = '0';
    this.scene.add(model.object);
    frame(this.camera, model.bounds.getBoundingSphere(new THREE.Sphere()), this.controls);
    this.state = 'base';
    this.timing.base = performance.now() - this.timing.start;
    this._firstFramePending = true;
    this.tick();
  }

  close() {
    if (this.model) {
      this.scene.remove(this.model.object);
      this.model.dispose();
      this.model = null;
    }
    for (const o of this.originals.values()) this.scene.remove(o);
    this.originals.clear();
    this.showingOriginal = false;
    $('original').checked = false;
    this.state = 'idle';
  }

  async goTo(splits) {
    if (!this.model) return;
    await this.model.refineTo({ splits });
    this.tick();
  }

  // The full-resolution original: lod.glb?level=full (or any glTF URL), shown instead of the
  // progressive mesh under the same camera.
  async loadOriginal(url = `/v1/models/${this.model.manifest.id}/lod.glb?level=full`) {
    if (!this.originals.has(url)) {
      const gltf = await new GLTFLoader().loadAsync(url);
      gltf.scene.visible = false;
      this.scene.add(gltf.scene);
      this.originals.set(url, gltf.scene);
    }
    return this.originals.get(url);
  }

  async showOriginal(on, url) {
    if (!this.model) return;
    const original = on ? await this.loadOriginal(url) : null;
    for (const o of this.originals.values()) o.visible = o === original;
    this.showingOriginal = on;
    this.model.object.visible = !on;
    $('original').checked = on;
    this.tick();
  }

  tick() {
    this.controls.update();
    const m = this.model;
    if (m && m.rec && $('auto').checked && !this.showingOriginal)
      m.update(this.camera, this.renderer.domElement.height);
    this.renderer.render(this.scene, this.camera);
    if (this._firstFramePending) {
      this._firstFramePending = false;
      this.timing.firstRender = performance.now() - this.timing.start;
    }
    if (m && m.rec && m.applied === m.totalSplits && !this.timing.full) this.timing.full = performance.now() - this.timing.start;
    this.frames++;
    const now = performance.now();
    if (now - this.fpsT > 500) {
      this.fps = (this.frames * 1000) / (now - this.fpsT);
      this.frames = 0;
      this.fpsT = now;
    }
    if (m && m.rec) this.hud();
  }

  hud() {
    const m = this.model, p = m.progress();
    const px = m.errorPixels(this.camera, this.renderer.domElement.height);
    $('level').value = String(m.applied);
    $('levelText').textContent = `${m.applied} / ${m.totalSplits} splits`;
    const t = (x) => (x ? x.toFixed(0) + ' ms' : '-');
    $('hud').textContent =
      `${this.showingOriginal ? 'ORIGINAL (full GLB)\n' : ''}faces   ${p.faces} / ${m.manifest.full.faces}\n` +
      `splits  ${p.splits} / ${p.totalSplits} (decoded ${m.decodedSplits})\n` +
      `bytes   ${fmtBytes(p.bytes)} (batches ${p.batches} / ${m.manifest.batches.length})\n` +
      `texture ${fmtBytes(p.textureBytes)} (${p.texturesFull ? 'full' : 'previews'})\n` +
      `error   ${px.toFixed(2)} px (${(p.error * 100).toFixed(3)}% of diagonal)\n` +
      `fps     ${this.fps.toFixed(0)}\n` +
      `first   ${t(this.timing.firstRender)}   full ${t(this.timing.full)}`;
  }

  // For tests: a fixed camera, one frame, the canvas as an image.
  capture() {
    this.paused = true;
    frame(this.camera, this.model.bounds.getBoundingSphere(new THREE.Sphere()), this.controls);
    this.renderer.render(this.scene, this.camera);
    return this.canvas.toDataURL('image/png');
  }
}

// ---------------------------------------------------------------- routing

let view = null;
const params = new URLSearchParams(location.search);
if (params.get('auto') === '0') $('auto').checked = false;
if (params.get('budget')) $('budget').value = params.get('budget');
window.viewer = {
  get view() { return view; },
  get model() { return view && view.model; },
  catalogueReady: false,
};

async function route() {
  const m = location.hash.match(/^#\/model\/([0-9a-f]{32})/);
  try {
    if (m) {
      $('catalogue').style.display = 'none';
      $('view').style.display = 'block';
      $('title').textContent = m[1];
      if (!view) view = new View();
      view.resize();
      await view.open(m[1]);
    } else {
      if (view) view.close();
      await showCatalogue();
    }
  } catch (e) {
    showError(e);
    if (view) view.state = 'failed';
  }
}
window.addEventListener('hashchange', route);
route();
