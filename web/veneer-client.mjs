// Veneer's browser client: turns a model of `veneer serve` into a three.js mesh that sharpens while
// it loads. The second implementation of proto/FORMAT.md (the first is proto/, C++); the render
// side follows core/refine.cpp (RenderMesh) so both build the same buffers, split for split.
//
//   import * as THREE from 'three';                  // an import map must resolve 'three'
//   import { VeneerModel } from '/web/veneer-client.mjs';
//   const model = new VeneerModel('/v1/models/<id>');
//   await model.load();                              // manifest + base (Draco in a Web Worker)
//   scene.add(model.object);                         // a THREE.Mesh, one group per material
//   model.addEventListener('progress', (e) => console.log(e.detail.faces, e.detail.bytes));
//   await model.refineTo({ faces: 5000 });           // or { splits }, { level: 'full' },
//                                                    // or { pixels: 1, camera, height }
//   // each frame: model.update(camera, renderer.domElement.height) refines (and coarsens, with
//   // autoCoarsen) to keep the screen-space error under options.errorPixels
//
// Layout on the GPU. One interleaved vertex buffer in core::RenderMesh's layout (per wedge, in
// wedge order: x y z, then the attribute row: every UV set's u v, the normal, the colour; read
// by three.js as position, uv, uv1.., normal, color InterleavedBufferAttributes) and the index
// buffer are allocated once for the full level (manifest.full) and updated in place with
// addUpdateRange (dirty blocks of 64 vertices / indices, merged). Splits append triangles of any
// material, so the GPU index buffer is cut into one region per material (plus one for triangles
// without a material); a triangle keeps its slot in its material's region, and geometry.groups
// holds one group per region: {start: region start, count: 3 * triangles so far}. Triangles are
// appended and truncated last-in first-out, so a region's used part stays contiguous. When a
// region fills up (the manifest has no per-material face counts) the index is laid out again,
// larger. The wire-order index buffer (FORMAT.md's corner ids) is kept on the CPU for the splits
// and for hash().
import * as THREE from 'three';

const NONE = 0xffffffff;
const MAX_PER_SPLIT = 65536;
const ERROR_CODE_ZERO = 2047;
const ESCAPE = 63;
const BLOCK = 6; // dirty tracking granularity: 64 elements

export class VeneerError extends Error {
  // stale: a file of the manifest has been replaced by a newer build of the model (a hashed URL
  // answered 404, FORMAT.md section 5 "Fetching"): load the model again
  constructor(message, { stale = false } = {}) {
    super(message);
    this.name = 'VeneerError';
    this.stale = stale;
  }
}
const corrupt = (m) => new VeneerError(m);

// ---------------------------------------------------------------- small pieces

// 32-bit FNV-1a over bytes, continued from `h` (the hash of lod_hash and hash()).
export function fnv1a32(bytes, h = 0x811c9dc5) {
  for (let i = 0; i < bytes.length; i++) h = Math.imul(h ^ bytes[i], 16777619) >>> 0;
  return h >>> 0;
}

function grow(arr, need) {
  if (need <= arr.length) return arr;
  const b = new arr.constructor(Math.max(need, arr.length * 2, 64));
  b.set(arr);
  return b;
}

class Reader {
  constructor(bytes, offset = 0, end = bytes.length) {
    this.b = bytes;
    this.p = offset;
    this.end = end;
    this.dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  }
  need(n, what) {
    if (this.end - this.p < n) throw corrupt(`${what} is truncated`);
  }
  u8(what = 'data') { this.need(1, what); return this.b[this.p++]; }
  u16(what = 'data') { this.need(2, what); const v = this.dv.getUint16(this.p, true); this.p += 2; return v; }
  u32(what = 'data') { this.need(4, what); const v = this.dv.getUint32(this.p, true); this.p += 4; return v; }
  f32(what = 'data') { this.need(4, what); const v = this.dv.getFloat32(this.p, true); this.p += 4; return v; }
  // LEB128, at most 10 bytes; returned modulo 2^32 * 2^21 (values here are far smaller)
  varint(what = 'data') {
    let v = 0, mul = 1;
    for (let i = 0; i < 10; i++) {
      const b = this.u8(what);
      v += (b & 0x7f) * mul;
      if (!(b & 0x80)) return v;
      mul *= 128;
    }
    throw corrupt(`${what}: varint longer than 10 bytes`);
  }
}

const unzigzag = (z) => (z >>> 1) ^ -(z & 1);
const bitLength = (v) => (v === 0 ? 0 : 32 - Math.clz32(v));

// One quantization grid (FORMAT.md section 2), dequantizing exactly like Draco in binary32.
class Grid {
  constructor(bits, origin, range) {
    this.bits = bits;
    this.dims = origin.length;
    this.origin = origin.map(Math.fround);
    this.range = Math.fround(range);
    this.max = bits >= 32 ? 0xffffffff : 2 ** bits - 1;
    this.delta = Math.fround(this.range / this.max);
  }
  dequantize(q, d) { return Math.fround(Math.fround(Math.fround(q) * this.delta) + this.origin[d]); }
  quantize(v, d) {
    const q = Math.floor(Math.fround(v - this.origin[d]) * (this.max / this.range) + 0.5);
    if (!(q > 0)) return 0;
    return q > this.max ? this.max : q;
  }
}

function readGrid(r, dims) {
  const bits = r.u8('grid');
  const origin = [];
  for (let d = 0; d < dims; d++) origin.push(r.f32('grid'));
  const range = r.f32('grid');
  if (!(bits >= 1 && bits <= 30) || !Number.isFinite(range) || !(range > 0) || !origin.every(Number.isFinite))
    throw corrupt('base mesh quantization header is invalid');
  return new Grid(bits, origin, range);
}

// ---------------------------------------------------------------- range decoder (FORMAT.md 4.1)

class RangeDecoder {
  constructor(bytes, start, end) {
    this.b = bytes;
    this.p = start;
    this.end = end;
    this.range = 0xffffffff;
    this.code = 0;
    this.overrun = 0;
    for (let i = 0; i < 5; i++) this.code = ((this.code << 8) | this.next()) >>> 0;
  }
  next() {
    if (this.p < this.end) return this.b[this.p++];
    this.overrun++;
    return 0;
  }
  bit(probs, i) {
    const prob = probs[i];
    const bound = (this.range >>> 11) * prob; // < 2^32, exact
    let b;
    if (this.code < bound) {
      this.range = bound;
      probs[i] = prob + ((2048 - prob) >> 5);
      b = 0;
    } else {
      this.code -= bound;
      this.range -= bound;
      probs[i] = prob - (prob >> 5);
      b = 1;
    }
    while (this.range < 0x1000000) {
      this.range = (this.range << 8) >>> 0;
      this.code = ((this.code << 8) | this.next()) >>> 0;
    }
    return b;
  }
  direct(n) {
    let v = 0;
    while (n-- > 0) {
      this.range >>>= 1;
      let b = 0;
      if (this.code >= this.range) {
        this.code -= this.range;
        b = 1;
      }
      v = v * 2 + b;
      while (this.range < 0x1000000) {
        this.range = (this.range << 8) >>> 0;
        this.code = ((this.code << 8) | this.next()) >>> 0;
      }
    }
    return v;
  }
  tree2(p) { // Tree(2): p has 4 entries
    let m = 1;
    for (let i = 0; i < 2; i++) m = (m << 1) | this.bit(p, m);
    return m - 4;
  }
  tree(p) { // Tree(6): p has 64 entries
    let m = 1;
    for (let i = 0; i < 6; i++) m = (m << 1) | this.bit(p, m);
    return m - 64;
  }
  uint(model) { // model: {tree: Uint16Array(64), second: Uint16Array(33)}; -1 when corrupt
    const n = this.tree(model.tree);
    if (n > 32) return -1;
    if (n < 2) return n;
    const hi = 2 | this.bit(model.second, n);
    const lo = this.direct(n - 2);
    return n < 32 ? ((hi << (n - 2)) | lo) >>> 0 : hi * 1073741824 + lo;
  }
  sint(model) { // NaN when corrupt
    const z = this.uint(model);
    if (z < 0) return NaN;
    return unzigzag(z);
  }
  uniform(n) { // -1 when out of range
    if (n === 0) return -1;
    const v = this.direct(bitLength(n - 1));
    return v < n ? v : -1;
  }
}

// FORMAT.md: the versions this client reads (2.0 predicts a normal component, 3.0 carries
// attribute rows through the chart's affine map, 4.0 codes the split vertex as a step up from
// the previous one; section 4.3)
const OLDEST_MAJOR = 1, FORMAT_MAJOR = 4, READS = '1.x, 2.x, 3.x and 4.x';
const MAX_PREDICTED_NORMAL_BITS = 26; // max^2 stays exact in a double

const probs = (n) => new Uint16Array(n).fill(1024);
const uintModel = () => ({ tree: probs(64), second: probs(33) });

class Models {
  constructor(stride) {
    this.error = uintModel();
    this.ds = [uintModel(), uintModel(), uintModel()];
    this.dt = [uintModel(), uintModel(), uintModel()];
    this.sStays = probs(1); // 3.0
    this.sUp = probs(1); // 4.0: s at or above the previous split's vertex, by sStep
    this.sStep = uintModel();
    this.nWedges = uintModel();
    this.nTris = uintModel();
    this.nMoves = uintModel();
    this.nUpdates = uintModel();
    this.nExtra = uintModel();
    this.flags = probs(3); // at_t, same_material, same_part
    this.attrRef = probs(64);
    this.normalPredicted = uintModel();
    this.attr = [];
    for (let k = 0; k < stride; k++) this.attr.push(uintModel());
    this.triRef = [probs(64), probs(64), probs(64)];
    // 3.0: regular new triangles (one corner at s, one at t)
    this.triRegular = probs(1);
    this.triSlot = probs(4);
    this.triOrient = probs(3);
    this.triSRef = probs(64);
    this.triTRef = probs(64);
    this.triXRef = probs(64);
    this.moveRef = probs(64);
    this.updateRef = probs(64);
    this.cornerRef = probs(64);
    this.moved = probs(8);
    this.movedSide = [probs(8), probs(8), probs(8)]; // 2.0: by predicted side (s, t, unknown)
  }
}

// ---------------------------------------------------------------- decoded record

// Base + decoded splits, the shape of core::ProgressiveMesh: per split its vertex, S' and T',
// error and [begin, end) rows of new wedges, new triangles, moved corners, wedge updates and
// wedge moves. Attribute rows are dequantized floats.
class Record {
  constructor(stride) {
    this.stride = stride;
    // splits: those of the batches decoded whole, which the mesh may show; filled: the entries
    // written, which run ahead of splits while a batch is being decoded in slices
    this.splits = 0;
    this.filled = 0;
    this.sVertex = new Uint32Array(64);
    this.sPos = new Float32Array(64 * 6);
    this.sError = new Float32Array(64);
    this.sOff = new Uint32Array(64 * 10); // wb we tb te cb ce ub ue mb me
    this.nw = 0; this.nwPos = new Uint32Array(64); this.nwAttr = new Float32Array(64 * stride);
    this.nt = 0; this.ntWedge = new Uint32Array(192); this.ntMat = new Uint32Array(64); this.ntPart = new Uint32Array(64);
    this.mc = 0; this.mcCorner = new Uint32Array(64); this.mcWedge = new Uint32Array(64);
    this.up = 0; this.upWedge = new Uint32Array(64); this.upAttr = new Float32Array(64 * stride);
    this.mv = 0; this.mvWedge = new Uint32Array(64);
  }
  mark() { return [this.filled, this.nw, this.nt, this.mc, this.up, this.mv]; }
  reset(m) { [this.filled, this.nw, this.nt, this.mc, this.up, this.mv] = m; }
  // faces, wedges with the first k splits (k <= splits), relative to the base counts
  trisBefore(k) { return k < this.filled ? this.sOff[k * 10 + 2] : this.nt; }
  wedgesBefore(k) { return k < this.filled ? this.sOff[k * 10] : this.nw; }
}

// ---------------------------------------------------------------- base (FORMAT.md section 3)

function parseBaseHeader(bytes) {
  if (bytes.length < 8 || bytes[0] !== 0x56 || bytes[1] !== 0x4e || bytes[2] !== 0x42 || bytes[3] !== 0x4d)
    throw corrupt('not a Veneer base mesh (bad magic)');
  const r = new Reader(bytes, 4);
  const major = r.u8(), minor = r.u8();
  r.u16();
  if (major < OLDEST_MAJOR || major > FORMAT_MAJOR) throw new VeneerError(`base mesh format ${major}.${minor} (this client reads ${READS})`);
  const h = { P: r.u32('base header'), W: r.u32('base header'), F: r.u32('base header'), M: r.u32('base header'),
    N: r.u32('base header'), uvSets: r.u8('base header'), normals: r.u8('base header'), colors: r.u8('base header') };
  r.u8('base header');
  if (h.P > 2 ** 26 || h.W > 2 ** 28 || h.F > 2 ** 27 || h.M > 2 ** 20 || h.N > 2 ** 20)
    throw corrupt('base mesh counts exceed the decoder\'s limits');
  if (h.uvSets > 8 || h.normals > 1 || h.colors > 1) throw corrupt('base mesh header has invalid flags');
  if (h.P === 0 || h.W < h.P || h.F === 0) throw corrupt('base mesh header has inconsistent counts');
  const q = { position: readGrid(r, 3), uv: [], normal: null, color: null };
  for (let s = 0; s < h.uvSets; s++) q.uv.push(readGrid(r, 2));
  if (h.normals) q.normal = readGrid(r, 3);
  if (h.colors) q.color = readGrid(r, 4);
  h.q = q;
  h.diagonal = r.f32('base header');
  const dracoBytes = r.u32('base header');
  if (dracoBytes > r.end - r.p) throw corrupt('base mesh Draco block is truncated');
  h.draco = bytes.slice(r.p, r.p + dracoBytes);
  checkDracoHeader(h.draco, h.F, h.W);
  h.trailer = r.p + dracoBytes;
  h.stride = 2 * h.uvSets + (h.normals ? 3 : 0) + (h.colors ? 4 : 0);
  // grid of each attribute row component
  h.rowGrids = [];
  h.rowDims = [];
  for (const g of q.uv) for (let d = 0; d < 2; d++) { h.rowGrids.push(g); h.rowDims.push(d); }
  if (q.normal) for (let d = 0; d < 3; d++) { h.rowGrids.push(q.normal); h.rowDims.push(d); }
  if (q.color) for (let d = 0; d < 4; d++) { h.rowGrids.push(q.color); h.rowDims.push(d); }
  return h;
}

// Draco sizes its buffers by the counts at the start of its block before it reads what they
// count, so the block must be what the encoder writes (FORMAT.md section 3, as
// proto::decode_base checks): "DRACO", bitstream 2.2, a triangle mesh, the
// sequential method, no flags, then the face and point counts (LEB128) of the base header.
function checkDracoHeader(d, faces, points) {
  if (d.length < 13 || String.fromCharCode(...d.subarray(0, 5)) !== 'DRACO') throw corrupt('base mesh Draco block has no Draco header');
  if (d[5] !== 2 || d[6] !== 2 || d[7] !== 1 || d[8] !== 0 || d[9] !== 0 || d[10] !== 0)
    throw corrupt(`base mesh Draco block is not a sequentially coded mesh of bitstream 2.2 (version ${d[5]}.${d[6]}, type ${d[7]}, method ${d[8]})`);
  let p = 11;
  const varint = () => {
    let x = 0;
    for (let shift = 0; shift <= 28; shift += 7) {
      if (p >= d.length) break;
      const b = d[p++];
      x += (b & 0x7f) * 2 ** shift;
      if (!(b & 0x80)) return x <= 0xffffffff ? x : -1;
    }
    return -1;
  };
  const f = varint(), n = f < 0 ? -1 : varint();
  if (f < 0 || n < 0) throw corrupt('base mesh Draco block\'s counts are truncated');
  if (f !== faces || n !== points)
    throw corrupt(`base mesh Draco block counts ${f} faces and ${n} points, the header ${faces} and ${points}`);
}

function readRuns(r, n, limit, what) {
  const out = new Uint32Array(n);
  let at = 0;
  while (at < n) {
    const run = r.varint(what), v = r.varint(what);
    if (run === 0 || run > n - at || v > limit) throw corrupt(`base mesh ${what} are invalid`);
    out.fill(v === 0 ? NONE : v - 1, at, at + run);
    at += run;
  }
  return out;
}

// The decoded Draco block + the trailer -> the base mesh, checked like proto::decode_base.
function finishBase(bytes, h, dm) {
  const { P, W, F } = h;
  const expected = 1 + h.uvSets + h.normals + h.colors;
  if (dm.points !== W || dm.faces !== F || dm.attributes.length !== expected)
    throw corrupt('base mesh Draco block does not match its header (points, faces or attributes)');
  const r = new Reader(bytes, h.trailer);
  const wedgePos = new Uint32Array(W);
  let prev = 0;
  for (let i = 0; i < W; i++) {
    const p = prev + unzigzag(r.varint('base mesh wedge links') % 4294967296);
    if (p < 0 || p >= P) throw corrupt(`base mesh wedge ${i} names a position out of range`);
    wedgePos[i] = p;
    prev = p;
  }
  const triMat = readRuns(r, F, h.M, 'material runs');
  const triPart = readRuns(r, F, h.N, 'part runs');
  for (let t = 0; t < F; t++) if (triPart[t] === NONE) throw corrupt('base mesh triangle without a part');
  const indices = dm.indices;
  for (let i = 0; i < indices.length; i++) if (indices[i] >= W) throw corrupt('base mesh face names a point out of range');
  const onGrid = (att, g, what) => {
    if (att.components !== g.dims) throw corrupt(`base mesh ${what} have ${att.components} components, not ${g.dims}`);
    const v = att.values;
    for (let i = 0; i < v.length; i++) {
      const d = i % g.dims;
      if (g.dequantize(g.quantize(v[i], d), d) !== v[i]) throw corrupt(`base mesh ${what} are not on the header's grid`);
    }
  };
  onGrid(dm.attributes[0], h.q.position, 'positions');
  const wxyz = dm.attributes[0].values;
  const positions = new Float32Array(P * 3);
  const seen = new Uint8Array(P);
  for (let w = 0; w < W; w++) {
    const p = wedgePos[w];
    if (seen[p]) {
      for (let d = 0; d < 3; d++)
        if (!Object.is(positions[p * 3 + d], wxyz[w * 3 + d])) throw corrupt('base mesh wedges of one position disagree');
    } else {
      for (let d = 0; d < 3; d++) positions[p * 3 + d] = wxyz[w * 3 + d];
      seen[p] = 1;
    }
  }
  // attribute rows, wedge-major
  const stride = h.stride;
  const rows = new Float32Array(W * stride);
  let att = 1, k = 0;
  const put = (a, dims) => {
    for (let w = 0; w < W; w++) for (let d = 0; d < dims; d++) rows[w * stride + k + d] = a.values[w * dims + d];
    k += dims;
  };
  for (let s = 0; s < h.uvSets; s++) { onGrid(dm.attributes[att], h.q.uv[s], 'UVs'); put(dm.attributes[att++], 2); }
  if (h.normals) { onGrid(dm.attributes[att], h.q.normal, 'normals'); put(dm.attributes[att++], 3); }
  if (h.colors) { onGrid(dm.attributes[att], h.q.color, 'colours'); put(dm.attributes[att++], 4); }
  return { positions, wedgePos, rows, indices, triMat, triPart };
}

// ---------------------------------------------------------------- batches (FORMAT.md section 4)

// The decoder's topology (proto::Topology): quantized values, corners per position.
class Topology {
  constructor(h, base) {
    const { P, W, F, stride } = h;
    this.h = h;
    this.stride = stride;
    this.P = P; this.W = W; this.F = F;
    this.M = h.M; this.N = h.N;
    this.pos = new Int32Array(P * 3);
    const g = h.q.position;
    for (let p = 0; p < P; p++) for (let d = 0; d < 3; d++) this.pos[p * 3 + d] = g.quantize(base.positions[p * 3 + d], d);
    this.wedgePos = base.wedgePos.slice();
    this.wedgeAttr = new Int32Array(W * stride);
    for (let w = 0; w < W; w++)
      for (let k = 0; k < stride; k++) this.wedgeAttr[w * stride + k] = h.rowGrids[k].quantize(base.rows[w * stride + k], h.rowDims[k]);
    this.cornerWedge = base.indices.slice();
    this.triMat = base.triMat.slice();
    this.triPart = base.triPart.slice();
    this.posCorners = [];
    for (let p = 0; p < P; p++) this.posCorners.push([]);
    for (let c = 0; c < F * 3; c++) this.posCorners[this.wedgePos[this.cornerWedge[c]]].push(c);
    this.errorCode = 0;
    this.rowMax = h.rowGrids.map((gr) => gr.max);
    // version 2: the normal's offset in a row when its largest component is predicted
    this.normalAt = h.q.normal && h.q.normal.bits <= MAX_PREDICTED_NORMAL_BITS ? 2 * h.uvSets : -1;
    this.nmax = h.q.normal ? h.q.normal.max : 0;
    this.predict = false; // set per batch from its major version
    this.v3 = false; // version 3 (set per batch): chart prediction, s_stays, new triangles by position
    this.v4 = false; // version 4 (set per batch): the split vertex as a step up
    this.prevS = 0;
    this.batches = 0; this.batchMajor = 0; this.models = null; // batches decoded; version 3 carries the models on
    this.listS = []; this.listT = []; this.listX = []; this.listX2 = []; this.keys = []; // 3.0: L by position (new triangles)
    this.chartRow = new Array(stride).fill(0);
    this.side = []; this.nextPos = []; this.prevPos = []; // fan sides (2.0)
    // split context
    this.corners = [];
    this.cands = [];
    this.markArr = new Uint32Array(W + 64);
    this.slot = new Uint32Array(W + 64);
    this.stamp = 0;
    // the split being decoded
    this.sd = { s: 0, qs: [0, 0, 0], qt: [0, 0, 0], error: 0, wedgePos: [], wedgeAttr: [], tris: [], triMat: [], triPart: [],
      moves: [], updWedge: [], updAttr: [], corners: [], lists: null };
    const sd = this.sd;
    sd.lists = [sd.wedgePos, sd.wedgeAttr, sd.tris, sd.triMat, sd.triPart, sd.moves, sd.updWedge, sd.updAttr, sd.corners];
  }

  addCand(w) {
    if (this.markArr[w] === this.stamp) return;
    this.markArr[w] = this.stamp;
    this.slot[w] = this.cands.length;
    this.cands.push(w);
  }
  buildContext(s, firstNew, nNew) {
    if (++this.stamp === 0x100000000) { this.markArr.fill(0); this.stamp = 1; }
    const need = firstNew + nNew;
    if (this.markArr.length < need) {
      this.markArr = grow(this.markArr, need + (need >> 1) + 16);
      this.slot = grow(this.slot, this.markArr.length);
    }
    // C: the corners at s, ascending (insertion sort for the handful a position usually has; a
    // vertex of very high valence costs n log n, not n^2)
    const src = this.posCorners[s], C = this.corners;
    C.length = 0;
    if (src.length > 32) {
      for (let i = 0; i < src.length; i++) C.push(src[i]);
      C.sort((a, b) => a - b);
    } else {
      for (let i = 0; i < src.length; i++) {
        const c = src[i];
        let j = C.length;
        C.push(c);
        while (j > 0 && C[j - 1] > c) { C[j] = C[j - 1]; j--; }
        C[j] = c;
      }
    }
    this.cands.length = 0;
    for (let j = 0; j < nNew; j++) this.addCand(firstNew + j);
    const cw = this.cornerWedge;
    for (let i = 0; i < C.length; i++) this.addCand(cw[C[i]]);
    for (let i = 0; i < C.length; i++) {
      const c = C[i], b = c - (c % 3);
      this.addCand(cw[b + ((c % 3) + 1) % 3]);
      this.addCand(cw[b + ((c % 3) + 2) % 3]);
    }
  }
  // FORMAT.md 4.3 "Fan side" (version 2): for each corner of C, 1 when its triangle goes with t
  // (read from the new triangles), 0 when it stays with s, 2 when the new triangles do not say.
  predictSides(s, tp, W) {
    const C = this.corners, n = C.length, sd = this.sd, cw = this.cornerWedge, wp = this.wedgePos;
    const side = this.side, nextPos = this.nextPos, prevPos = this.prevPos;
    side.length = n; nextPos.length = n; prevPos.length = n;
    for (let i = 0; i < n; i++) {
      const c = C[i], b = c - (c % 3);
      side[i] = 2;
      nextPos[i] = wp[cw[b + ((c % 3) + 1) % 3]];
      prevPos[i] = wp[cw[b + ((c % 3) + 2) % 3]];
    }
    const posOf = (w) => (w < W ? wp[w] : sd.wedgePos[w - W]);
    const cut = [], seeds = [];
    for (let q = 0; q < sd.tris.length; q += 3) {
      const p0 = posOf(sd.tris[q]), p1 = posOf(sd.tris[q + 1]), p2 = posOf(sd.tris[q + 2]);
      // the corners of s and t (the last match, as the C++ decoder: bytes decide, valid or not)
      const is = p2 === s ? 2 : p1 === s ? 1 : p0 === s ? 0 : -1;
      const it = p2 === tp ? 2 : p1 === tp ? 1 : p0 === tp ? 0 : -1;
      if (is < 0 || it < 0 || cut.length === 2) return;
      const x = [p0, p1, p2][3 - is - it];
      // (s, t, x) counter-clockwise: t's neighbour across t-x had x -> s before the split; (s, x, t): s -> x
      const stx = (is + 1) % 3 === it;
      let seed = n;
      for (let i = 0; i < n && seed === n; i++) if (stx ? prevPos[i] === x : nextPos[i] === x) seed = i;
      if (seed === n) return;
      cut.push(x);
      seeds.push(seed);
    }
    if (!cut.length) return;
    for (let i = 0; i < n; i++) side[i] = 0;
    const isCut = (y) => y === cut[0] || (cut.length === 2 && y === cut[1]);
    for (const seed of seeds) {
      side[seed] = 1;
      for (let dir = 0; dir < 2; dir++) {
        let i = seed;
        for (let steps = 0; steps < n; steps++) {
          const y = dir ? nextPos[i] : prevPos[i];
          if (isCut(y)) break;
          let j = n;
          for (let q = 0; q < n && j === n; q++) if (dir ? prevPos[q] === y : nextPos[q] === y) j = q;
          if (j === n || side[j] === 1) break;
          side[j] = 1;
          i = j;
        }
      }
    }
  }
  // a wedge reference: -1 when corrupt
  ref(d, model, n) {
    const sym = d.tree(model);
    if (sym === ESCAPE) return d.uniform(n);
    if (sym >= this.cands.length) return -1;
    const w = this.cands[sym];
    return w < n ? w : -1;
  }

  // FORMAT.md 4.3 (version 2): the row index of the normal component predicted from the other
  // two (the largest in the reference, ref[refOff..], zeros when ref is null), or -1.
  predictedComponent(ref, refOff) {
    if (!this.predict || this.normalAt < 0) return -1;
    const M = this.nmax, na = this.normalAt;
    let best = 0, largest = -1;
    for (let k = 0; k < 3; k++) {
      const c = Math.abs(2 * (ref ? ref[refOff + na + k] : 0) - M);
      if (c > largest) { largest = c; best = k; }
    }
    return na + best;
  }
  // The prediction of row component j from the row's other two normal components (out[at..]):
  // in centred units c = 2q - max, the rounded square root of max^2 minus their squares, with the
  // reference's sign. Integers below 2^53 throughout, so it equals the C++ decoder's.
  predictNormal(out, at, j, ref, refOff) {
    const M = this.nmax, na = this.normalAt;
    let rest = M * M;
    for (let k = na; k < na + 3; k++)
      if (k !== j) { const c = 2 * out[at + k] - M; rest -= c * c; }
    const x = rest > 0 ? rest : 0;
    let r = Math.floor(Math.sqrt(x));
    while (r * r > x) r--;
    while ((r + 1) * (r + 1) <= x) r++;
    if (x - r * r > r) r++;
    const c = 2 * (ref ? ref[refOff + j] : 0) - M < 0 ? -r : r;
    return Math.floor((c + M + 1) / 2);
  }
  // Decodes one attribute row against ref[refOff..] (zeros when ref is null) into out[at..];
  // returns '' or what is wrong.
  decodeRow(d, m, ref, refOff, out, at) {
    const stride = this.stride, j = this.predictedComponent(ref, refOff);
    while (out.length < at + stride) out.push(0); // no holes: j is written last
    for (let k = 0; k < stride; k++) {
      if (k === j) continue;
      const res = d.sint(m.attr[k]);
      if (Number.isNaN(res)) return 'attribute residual out of range';
      const val = (ref ? ref[refOff + k] : 0) + res;
      if (val < 0 || val > this.rowMax[k]) return 'attribute off the grid';
      out[at + k] = val;
    }
    if (j >= 0) {
      const res = d.sint(m.normalPredicted);
      if (Number.isNaN(res)) return 'attribute residual out of range';
      const val = this.predictNormal(out, at, j, ref, refOff) + res;
      if (val < 0 || val > this.nmax) return 'attribute off the grid';
      out[at + j] = val;
    }
    return '';
  }

  // FORMAT.md 4.3 "Chart prediction" (version 3): the row of wedge w (at s) carried to position
  // to[0..2] through the affine map of the triangle of C with w at s whose sector holds `to`.
  // The same double operations, in the same order, as the C++ coder. Returns this.chartRow, or
  // null when no triangle of C has w at s with a non-degenerate shape (or before version 3).
  chartPredict(s, w, to) {
    if (!this.v3) return null;
    const C = this.corners, cw = this.cornerWedge, wp = this.wedgePos, pos = this.pos, stride = this.stride;
    const sx = pos[s * 3], sy = pos[s * 3 + 1], sz = pos[s * 3 + 2];
    const dx = to[0] - sx, dy = to[1] - sy, dz = to[2] - sz;
    let found = false, bestPen = 0, al = 0, be = 0, wa = 0, wb = 0;
    for (let i = 0; i < C.length; i++) {
      const c = C[i];
      if (cw[c] !== w) continue;
      const b = c - (c % 3);
      const xa = cw[b + ((c % 3) + 1) % 3], xb = cw[b + ((c % 3) + 2) % 3];
      const pa = wp[xa] * 3, pb = wp[xb] * 3;
      const e10 = pos[pa] - sx, e11 = pos[pa + 1] - sy, e12 = pos[pa + 2] - sz;
      const e20 = pos[pb] - sx, e21 = pos[pb + 1] - sy, e22 = pos[pb + 2] - sz;
      const g11 = e10 * e10 + e11 * e11 + e12 * e12;
      const g12 = e10 * e20 + e11 * e21 + e12 * e22;
      const g22 = e20 * e20 + e21 * e21 + e22 * e22;
      const r1 = e10 * dx + e11 * dy + e12 * dz;
      const r2 = e20 * dx + e21 * dy + e22 * dz;
      const det = g11 * g22 - g12 * g12;
      if (!(det > 0)) continue;
      const a1 = (g22 * r1 - g12 * r2) / det, b1 = (g11 * r2 - g12 * r1) / det;
      const pen = (a1 < 0 ? a1 * a1 : 0) + (b1 < 0 ? b1 * b1 : 0);
      if (found && !(pen < bestPen)) continue;
      found = true;
      bestPen = pen; al = a1; be = b1; wa = xa; wb = xb;
      if (pen === 0) break; // no later corner can do better (the first wins ties)
    }
    if (!found) return null;
    const A = this.wedgeAttr, out = this.chartRow, us = w * stride, ua = wa * stride, ub = wb * stride;
    for (let k = 0; k < stride; k++) {
      let v = A[us + k] + al * (A[ua + k] - A[us + k]) + be * (A[ub + k] - A[us + k]);
      v = Math.min(Math.max(v, 0), this.rowMax[k]);
      out[k] = Math.floor(v + 0.5);
    }
    return out;
  }

  // Decodes one split into this.sd (FORMAT.md 4.3); returns '' or what is wrong.
  decodeSplit(d, m) {
    const stride = this.stride, P = this.P, W = this.W, F = this.F, sd = this.sd;
    for (const a of sd.lists) if (a.length) a.length = 0;
    let s;
    if (this.v4) { // a step up from the previous split's vertex, else an id below it
      if (d.bit(m.sUp, 0) === 1) {
        const step = d.uint(m.sStep);
        if (step < 0 || step >= P - this.prevS) return 'split vertex out of range';
        s = this.prevS + step;
      } else {
        s = d.uniform(this.prevS);
        if (s < 0) return 'split vertex out of range';
      }
      this.prevS = s;
    } else {
      s = d.uniform(P);
      if (s < 0) return 'split vertex out of range';
    }
    sd.s = s;
    const de = d.uint(m.error);
    if (de < 0 || de > ERROR_CODE_ZERO || this.errorCode + de > ERROR_CODE_ZERO) return 'error code out of range';
    sd.error = this.errorCode + de;
    const maxp = this.h.q.position.max;
    const stays = this.v3 && d.bit(m.sStays, 0) === 1; // 3.0: s keeps its place
    if (stays) for (let dd = 0; dd < 3; dd++) sd.qs[dd] = this.pos[s * 3 + dd];
    for (let k = stays ? 1 : 0; k < 2; k++)
      for (let dd = 0; dd < 3; dd++) {
        const delta = d.sint(k ? m.dt[dd] : m.ds[dd]);
        if (Number.isNaN(delta)) return 'position delta out of range';
        const old = this.pos[s * 3 + dd];
        const val = (k ? 2 * old - sd.qs[dd] : old) + delta;
        if (val < 0 || val > maxp) return 'position off the grid';
        (k ? sd.qt : sd.qs)[dd] = val;
      }
    const nw = d.uint(m.nWedges);
    if (nw < 0 || nw > MAX_PER_SPLIT) return 'new wedge count out of range';
    this.buildContext(s, W, nw);
    const cands = this.cands;
    for (let j = 0; j < nw; j++) {
      let pos = P;
      if (!d.bit(m.flags, 0)) {
        pos = d.uniform(P + 1);
        if (pos < 0) return 'new wedge position out of range';
      }
      sd.wedgePos.push(pos);
      if (!stride) continue;
      const sym = d.tree(m.attrRef);
      if (sym === ESCAPE) return 'attribute reference escape is not used in version 1.0';
      let refArr = null, refOff = 0;
      if (sym) {
        if (sym - 1 >= cands.length) return 'attribute reference out of range';
        const w = cands[sym - 1];
        if (w >= W && w - W >= j) return 'attribute reference names a wedge not decoded yet';
        const chart = w < W && pos === P ? this.chartPredict(s, w, sd.qt) : null;
        if (chart) refArr = chart;
        else if (w < W) { refArr = this.wedgeAttr; refOff = w * stride; } else { refArr = sd.wedgeAttr; refOff = (w - W) * stride; }
      }
      const err = this.decodeRow(d, m, refArr, refOff, sd.wedgeAttr, sd.wedgeAttr.length);
      if (err) return err;
    }
    const nt = d.uint(m.nTris);
    if (nt < 0 || nt > MAX_PER_SPLIT) return 'new triangle count out of range';
    const C = this.corners;
    const posOf = (w) => (w < W ? this.wedgePos[w] : sd.wedgePos[w - W]);
    // 3.0 (FORMAT.md 4.3 "New triangle"): L split by position: at s, at t, elsewhere
    const ls = this.listS, lt = this.listT, lx = this.listX;
    if (this.v3) {
      ls.length = 0; lt.length = 0; lx.length = 0;
      for (let i = 0; i < cands.length; i++) {
        const w = cands[i], p = posOf(w);
        (p === s ? ls : p === P ? lt : lx).push(w);
      }
      // Lx by (d . e)^2 / (d . d), e = T' - S', d = 2 xyz - S' - T': nearest first to the plane
      // through the middle of s'-t' at right angles to it (a stable sort: L's order on ties)
      const qs = sd.qs, qt = sd.qt, pos = this.pos;
      const e0 = qt[0] - qs[0], e1 = qt[1] - qs[1], e2 = qt[2] - qs[2];
      const keys = this.keys, big = lx.length > 32;
      keys.length = lx.length;
      const pairs = big ? [] : null;
      for (let i = 0; i < lx.length; i++) { // keys computed, then a stable sort (by insertion when short)
        const w = lx[i], x = posOf(w) * 3;
        const d0 = 2 * pos[x] - qs[0] - qt[0], d1 = 2 * pos[x + 1] - qs[1] - qt[1], d2 = 2 * pos[x + 2] - qs[2] - qt[2];
        const de = d0 * e0 + d1 * e1 + d2 * e2, dd = d0 * d0 + d1 * d1 + d2 * d2;
        const k = dd > 0 ? (de * de) / dd : 0;
        if (big) { pairs.push({ k, w }); continue; }
        let j = i;
        for (; j > 0 && k < keys[j - 1]; j--) { keys[j] = keys[j - 1]; lx[j] = lx[j - 1]; }
        keys[j] = k; lx[j] = w;
      }
      if (big) {
        pairs.sort((a, b) => (a.k < b.k ? -1 : a.k > b.k ? 1 : 0)); // stable (ES2019)
        for (let i = 0; i < pairs.length; i++) lx[i] = pairs[i].w;
      }
    }
    const inList = (model, list) => {
      const sym = d.tree(model);
      if (sym === ESCAPE) return d.uniform(W + nw);
      if (sym >= list.length) return -1;
      return list[sym];
    };
    let orient0 = -1, x0 = -1;
    for (let i = 0; i < nt; i++) {
      if (this.v3 && d.bit(m.triRegular, 0)) {
        const ks = d.tree2(m.triSlot);
        if (ks > 2) return 'triangle slot out of range';
        const orient = d.bit(m.triOrient, i === 0 || orient0 < 0 ? 0 : 1 + orient0);
        const kt = (ks + (orient ? 1 : 2)) % 3, kx = 3 - ks - kt;
        let xl = lx;
        if (i > 0) { xl = this.listX2; xl.length = 0; for (let j = 0; j < lx.length; j++) if (posOf(lx[j]) !== x0) xl.push(lx[j]); }
        const ws = inList(m.triSRef, ls), wt = ws < 0 ? -1 : inList(m.triTRef, lt), wx = wt < 0 ? -1 : inList(m.triXRef, xl);
        if (ws < 0 || wt < 0 || wx < 0) return 'triangle wedge out of range';
        const px = posOf(wx);
        if (posOf(ws) !== s || posOf(wt) !== P || px === s || px === P) return 'a regular triangle\'s wedges are not at s, t and a third place';
        const at = sd.tris.length;
        sd.tris.push(0, 0, 0);
        sd.tris[at + ks] = ws; sd.tris[at + kt] = wt; sd.tris[at + kx] = wx;
        if (i === 0) { orient0 = orient; x0 = px; }
      } else {
        for (let k = 0; k < 3; k++) {
          const w = this.ref(d, m.triRef[k], W + nw);
          if (w < 0) return 'triangle wedge out of range';
          sd.tris.push(w);
        }
      }
      const pmat = C.length ? this.triMat[(C[0] / 3) | 0] : 0;
      const ppart = C.length ? this.triPart[(C[0] / 3) | 0] : 0;
      let mat = pmat, part = ppart;
      if (!d.bit(m.flags, 1)) {
        mat = d.uniform(this.M + 1);
        if (mat < 0) return 'material out of range';
        if (mat === this.M) mat = NONE;
      }
      if (!d.bit(m.flags, 2)) {
        part = d.uniform(this.N);
        if (part < 0) return 'part out of range';
      }
      sd.triMat.push(mat);
      sd.triPart.push(part);
    }
    let n = d.uint(m.nMoves);
    if (n < 0 || n > MAX_PER_SPLIT) return 'wedge move count out of range';
    for (let i = 0; i < n; i++) {
      const w = this.ref(d, m.moveRef, W);
      if (w < 0) return 'moved wedge out of range';
      sd.moves.push(w);
    }
    n = d.uint(m.nUpdates);
    if (n < 0 || n > MAX_PER_SPLIT) return 'wedge update count out of range';
    for (let u = 0; u < n; u++) {
      const w = this.ref(d, m.updateRef, W);
      if (w < 0) return 'updated wedge out of range';
      sd.updWedge.push(w);
      const chart = this.chartPredict(s, w, sd.qs); // version 3: carried to s's new place
      const err = chart ? this.decodeRow(d, m, chart, 0, sd.updAttr, sd.updAttr.length)
        : this.decodeRow(d, m, this.wedgeAttr, w * stride, sd.updAttr, sd.updAttr.length);
      if (err) return err;
    }
    if (this.predict) this.predictSides(s, P, W);
    for (let i = 0; i < C.length; i++) {
      if (!(this.predict ? d.bit(m.movedSide[this.side[i]], Math.min(i, 7)) : d.bit(m.moved, Math.min(i, 7)))) continue;
      const w = this.ref(d, m.cornerRef, W + nw);
      if (w < 0) return 'moved corner wedge out of range';
      sd.corners.push(C[i], w);
    }
    n = d.uint(m.nExtra);
    if (n < 0 || n > MAX_PER_SPLIT) return 'extra corner count out of range';
    const cornersAfter = 3 * (F + nt);
    for (let i = 0; i < n; i++) {
      const c = d.uniform(cornersAfter);
      if (c < 0) return 'moved corner out of range';
      const w = this.ref(d, m.cornerRef, W + nw);
      if (w < 0) return 'moved corner wedge out of range';
      sd.corners.push(c, w);
    }
    return '';
  }

  // Applies this.sd to the topology (proto's apply(), the same on both sides).
  apply() {
    const sd = this.sd, stride = this.stride;
    const tpos = this.P;
    const P1 = this.P + 1, W1 = this.W + sd.wedgePos.length, F1 = this.F + sd.triMat.length;
    this.pos = grow(this.pos, P1 * 3);
    this.wedgePos = grow(this.wedgePos, W1);
    this.wedgeAttr = grow(this.wedgeAttr, W1 * stride);
    this.cornerWedge = grow(this.cornerWedge, F1 * 3);
    this.triMat = grow(this.triMat, F1);
    this.triPart = grow(this.triPart, F1);
    for (let d = 0; d < 3; d++) { this.pos[sd.s * 3 + d] = sd.qs[d]; this.pos[tpos * 3 + d] = sd.qt[d]; }
    this.P = P1;
    this.posCorners.push([]);
    for (let j = 0; j < sd.wedgePos.length; j++) {
      const w = this.W++;
      this.wedgePos[w] = sd.wedgePos[j];
      for (let k = 0; k < stride; k++) this.wedgeAttr[w * stride + k] = sd.wedgeAttr[j * stride + k];
    }
    for (const w of sd.moves) {
      const from = this.wedgePos[w];
      if (from === tpos) continue;
      const list = this.posCorners[from], to = this.posCorners[tpos];
      for (let i = 0; i < list.length;) {
        const c = list[i];
        if (this.cornerWedge[c] === w) {
          to.push(c);
          list[i] = list[list.length - 1];
          list.pop();
        } else i++;
      }
      this.wedgePos[w] = tpos;
    }
    for (let u = 0; u < sd.updWedge.length; u++)
      for (let k = 0; k < stride; k++) this.wedgeAttr[sd.updWedge[u] * stride + k] = sd.updAttr[u * stride + k];
    for (let i = 0; i < sd.triMat.length; i++) {
      const t = this.F++;
      for (let k = 0; k < 3; k++) {
        const w = sd.tris[i * 3 + k];
        this.cornerWedge[t * 3 + k] = w;
        this.posCorners[this.wedgePos[w]].push(t * 3 + k);
      }
      this.triMat[t] = sd.triMat[i];
      this.triPart[t] = sd.triPart[i];
    }
    for (let i = 0; i < sd.corners.length; i += 2) {
      const c = sd.corners[i], w = sd.corners[i + 1];
      const from = this.wedgePos[this.cornerWedge[c]], to = this.wedgePos[w];
      if (from !== to) {
        const list = this.posCorners[from];
        const at = list.indexOf(c);
        if (at >= 0) { list[at] = list[list.length - 1]; list.pop(); }
        this.posCorners[to].push(c);
      }
      this.cornerWedge[c] = w;
    }
    this.errorCode = sd.error;
  }
}

const errorValue = (code) => (code >= ERROR_CODE_ZERO ? 0 : Math.fround(2 ** (-code / 16)));

// Decodes one batch into `rec`, advancing `topo`. Throws VeneerError; a failure inside the splits
// leaves rec as it was and marks the topology failed (decode again from the base).
// Decodes one batch into topo and rec, as a generator: it yields after every `every` splits
// (so that a caller can give the page a turn) and returns the batch's split count. The batch's
// splits become visible (rec.splits) only once all of them decoded; a failure leaves rec as it
// was and marks topo failed.
function* decodeBatchSteps(bytes, topo, rec, every = Infinity) {
  if (rec.filled !== rec.splits) throw new VeneerError('a batch is being decoded');
  if (topo.failed) throw corrupt(`an earlier batch failed (${topo.failed}); decode again from the base`);
  if (bytes.length < 8 || bytes[0] !== 0x56 || bytes[1] !== 0x4e || bytes[2] !== 0x53 || bytes[3] !== 0x42)
    throw corrupt('not a Veneer refinement batch (bad magic)');
  const r = new Reader(bytes, 4);
  const major = r.u8(), minor = r.u8();
  r.u16();
  if (major < OLDEST_MAJOR || major > FORMAT_MAJOR) throw new VeneerError(`batch format ${major}.${minor} (this client reads ${READS})`);
  const first = r.u32('batch header'), count = r.u32('batch header'), positions = r.u32('batch header'),
    wedges = r.u32('batch header'), triangles = r.u32('batch header'), payload = r.u32('batch header');
  if (first !== rec.splits) throw corrupt(`batch starts at split ${first} but the mesh has ${rec.splits} splits applied`);
  if (positions !== topo.P || wedges !== topo.W || triangles !== topo.F)
    throw corrupt('batch header counts do not match the mesh it applies to');
  if (payload !== r.end - r.p) throw corrupt(`batch is truncated or has trailing bytes (payload ${payload}, have ${r.end - r.p})`);
  if (count + topo.P > 2 ** 26) throw corrupt('batch split count exceeds the decoder\'s limits');
  if (count > 64 + payload * 64) throw corrupt('batch split count is implausible for its size');
  // version 3 continues the models of the batch before, so the batches of a model share a version
  if (topo.batches > 0 && major !== topo.batchMajor) throw corrupt(`batch format ${major} after batches of format ${topo.batchMajor}`);
  const d = new RangeDecoder(bytes, r.p, r.end);
  const m = major >= 3 && topo.batches > 0 ? topo.models : new Models(topo.stride);
  topo.predict = major >= 2;
  topo.v3 = major >= 3;
  topo.v4 = major >= 4;
  topo.prevS = 0; // 4.0: the previous split's vertex, 0 at a batch's start
  const q = topo.h.q, stride = topo.stride, rg = topo.h.rowGrids, rd = topo.h.rowDims;
  const mark = rec.mark();
  const fail = (msg) => {
    rec.reset(mark);
    topo.failed = msg;
    return corrupt(msg);
  };
  let sinceYield = 0;
  for (let i = 0; i < count; i++) {
    if (++sinceYield > every) {
      sinceYield = 1;
      yield i;
    }
    const err = topo.decodeSplit(d, m);
    if (err) throw fail(`batch split ${first + i}: ${err}`);
    if (d.overrun > 4) throw fail(`batch payload ends inside split ${first + i}`);
    const sd = topo.sd;
    if (topo.F + sd.triMat.length > 2 ** 27) throw fail('batch exceeds the triangle limit');
    // append the split to the record (dequantized)
    const k = rec.filled;
    rec.sVertex = grow(rec.sVertex, k + 1);
    rec.sPos = grow(rec.sPos, (k + 1) * 6);
    rec.sError = grow(rec.sError, k + 1);
    rec.sOff = grow(rec.sOff, (k + 1) * 10);
    rec.sVertex[k] = sd.s;
    for (let dd = 0; dd < 3; dd++) {
      rec.sPos[k * 6 + dd] = q.position.dequantize(sd.qs[dd], dd);
      rec.sPos[k * 6 + 3 + dd] = q.position.dequantize(sd.qt[dd], dd);
    }
    rec.sError[k] = errorValue(sd.error);
    const o = k * 10;
    const nw = sd.wedgePos.length;
    rec.sOff[o] = rec.nw;
    rec.nwPos = grow(rec.nwPos, rec.nw + nw);
    rec.nwAttr = grow(rec.nwAttr, (rec.nw + nw) * stride);
    for (let j = 0; j < nw; j++, rec.nw++) {
      rec.nwPos[rec.nw] = sd.wedgePos[j];
      for (let c = 0; c < stride; c++) rec.nwAttr[rec.nw * stride + c] = rg[c].dequantize(sd.wedgeAttr[j * stride + c], rd[c]);
    }
    rec.sOff[o + 1] = rec.nw;
    const nt = sd.triMat.length;
    rec.sOff[o + 2] = rec.nt;
    rec.ntWedge = grow(rec.ntWedge, (rec.nt + nt) * 3);
    rec.ntMat = grow(rec.ntMat, rec.nt + nt);
    rec.ntPart = grow(rec.ntPart, rec.nt + nt);
    for (let j = 0; j < nt; j++, rec.nt++) {
      for (let c = 0; c < 3; c++) rec.ntWedge[rec.nt * 3 + c] = sd.tris[j * 3 + c];
      rec.ntMat[rec.nt] = sd.triMat[j];
      rec.ntPart[rec.nt] = sd.triPart[j];
    }
    rec.sOff[o + 3] = rec.nt;
    const nc = sd.corners.length / 2;
    rec.sOff[o + 4] = rec.mc;
    rec.mcCorner = grow(rec.mcCorner, rec.mc + nc);
    rec.mcWedge = grow(rec.mcWedge, rec.mc + nc);
    for (let j = 0; j < nc; j++, rec.mc++) {
      rec.mcCorner[rec.mc] = sd.corners[j * 2];
      rec.mcWedge[rec.mc] = sd.corners[j * 2 + 1];
    }
    rec.sOff[o + 5] = rec.mc;
    const nu = sd.updWedge.length;
    rec.sOff[o + 6] = rec.up;
    rec.upWedge = grow(rec.upWedge, rec.up + nu);
    rec.upAttr = grow(rec.upAttr, (rec.up + nu) * stride);
    for (let j = 0; j < nu; j++, rec.up++) {
      rec.upWedge[rec.up] = sd.updWedge[j];
      for (let c = 0; c < stride; c++) rec.upAttr[rec.up * stride + c] = rg[c].dequantize(sd.updAttr[j * stride + c], rd[c]);
    }
    rec.sOff[o + 7] = rec.up;
    const nm = sd.moves.length;
    rec.sOff[o + 8] = rec.mv;
    rec.mvWedge = grow(rec.mvWedge, rec.mv + nm);
    for (let j = 0; j < nm; j++) rec.mvWedge[rec.mv++] = sd.moves[j];
    rec.sOff[o + 9] = rec.mv;
    rec.filled++;
    topo.apply();
  }
  if (d.overrun > 4) throw fail('batch payload is truncated');
  rec.splits = rec.filled;
  topo.batches++;
  topo.batchMajor = major;
  topo.models = m; // version 3: the next batch continues these models
  return count;
}

// The same, at once; returns the split count.
function decodeBatch(bytes, topo, rec) {
  const it = decodeBatchSteps(bytes, topo, rec);
  for (;;) {
    const step = it.next();
    if (step.done) return step.value;
  }
}

// Gives the page a turn (input, rendering, the tasks queued meanwhile) between slices of work:
// a message to ourselves, a task queued behind the others (without setTimeout's 4 ms clamp, and
// unlike scheduler.yield, which would run ahead of them).
function yieldToPage() {
  return new Promise((resolve) => {
    const ch = new MessageChannel();
    ch.port1.onmessage = () => { ch.port1.close(); resolve(); };
    ch.port2.postMessage(0);
  });
}

// ---------------------------------------------------------------- manifest

const SAFE_URL = /^(base|batches\/[0-9]+|textures\/[A-Za-z0-9._-]+)$/;
const HASH = /^[0-9a-f]{16}$/;
// A file's URL relative to the model, with its content hash (FORMAT.md section 5, "Fetching"):
// the server answers `url?h=hash` as immutable while the file has that hash, and 404 once a
// newer build has replaced it, so a cache never mixes files of two builds.
function fileUrl(entry, key, baseUrl) {
  const url = new URL(entry[key], baseUrl);
  if (entry.hash != null) url.search = `h=${entry.hash}`; // absent in images of 4.0 and older manifests
  return url.href;
}
function validateManifest(m) {
  const bad = (what) => { throw corrupt(`manifest: ${what}`); };
  const isUint = (v) => Number.isInteger(v) && v >= 0;
  if (!m || typeof m !== 'object') bad('not an object');
  if (!m.format || !(m.format.major >= OLDEST_MAJOR && m.format.major <= FORMAT_MAJOR)) bad(`format ${m.format && m.format.major} (this client reads ${READS})`);
  if (typeof m.id !== 'string') bad('id');
  if (!Number.isFinite(m.diagonal)) bad('diagonal');
  const b = m.base;
  const hashOk = (x, required) => (x.hash == null ? !required : typeof x.hash === 'string' && HASH.test(x.hash));
  if (!b || !SAFE_URL.test(b.url) || b.url.includes('..') || !isUint(b.bytes) || !isUint(b.faces) || !isUint(b.wedges) ||
    !hashOk(b, true)) bad('base');
  if (!Array.isArray(m.batches)) bad('batches');
  let next = 0;
  m.batches.forEach((x, k) => {
    if (!x || !SAFE_URL.test(x.url) || !isUint(x.first_split) || !isUint(x.splits) || !isUint(x.faces) || !isUint(x.bytes) ||
      !Number.isFinite(x.error) || !hashOk(x, true)) bad(`batch ${k}`);
    if (x.first_split !== next) bad(`batch ${k} does not follow the previous one`);
    next += x.splits;
  });
  if (!m.full || !isUint(m.full.faces) || !isUint(m.full.wedges) || !isUint(m.full.positions)) bad('full');
  if (m.full.splits !== undefined && m.full.splits !== next) bad('full.splits is not the sum of the batches');
  if (!Array.isArray(m.levels)) bad('levels');
  const g = m.gltf;
  if (!g || !Array.isArray(g.materials) || !Array.isArray(g.textures) || !Array.isArray(g.images)) bad('gltf');
  for (const im of g.images) if (!im || !SAFE_URL.test(im.uri) || typeof im.mimeType !== 'string' || !hashOk(im, false)) bad('image entry');
  if (m.previews !== undefined) {
    if (!Array.isArray(m.previews)) bad('previews');
    for (const p of m.previews)
      if (!p || !isUint(p.image) || p.image >= g.images.length || !SAFE_URL.test(p.uri) || typeof p.mimeType !== 'string' ||
        !isUint(p.bytes) || !isUint(p.width) || !isUint(p.height) || !hashOk(p, false)) bad('preview entry');
  }
  return next;
}

// ---------------------------------------------------------------- materials

const WEBGL_FILTERS = { 9728: THREE.NearestFilter, 9729: THREE.LinearFilter, 9984: THREE.NearestMipmapNearestFilter,
  9985: THREE.LinearMipmapNearestFilter, 9986: THREE.NearestMipmapLinearFilter, 9987: THREE.LinearMipmapLinearFilter };
const WEBGL_WRAPPINGS = { 33071: THREE.ClampToEdgeWrapping, 33648: THREE.MirroredRepeatWrapping, 10497: THREE.RepeatWrapping };

// MeshStandardMaterials from the manifest's glTF materials, with GLTFLoader's conventions (so the
// progressive model and the original GLB look alike). Textures load in the background: first
// the manifest's previews (FORMAT.md "previews": a few KB each) where there are any, then, once
// every preview is in, the full images, each in a new THREE.Texture that takes the preview's
// place in its material. `ready` resolves when every texture has an image (a preview or the
// full one), `full` when no texture will change any more (every full image is in). With
// usePreviews false only full images load; with previewsOnly a texture that has a preview keeps
// it (thumbnails), and `full` follows `ready`.
// onBytes(n) counts the bytes of each image fetched.
function buildMaterials(manifest, baseUrl, hasColors, hasNormals, usePreviews, previewsOnly, onBytes) {
  const g = manifest.gltf;
  const previewOf = new Map();
  if (usePreviews && Array.isArray(manifest.previews)) for (const p of manifest.previews) previewOf.set(p.image, p);
  const fetchImage = (entry) => {
    const url = fileUrl(entry, 'uri', baseUrl), bytes = entry.bytes;
    const p = typeof createImageBitmap !== 'undefined'
      ? new THREE.ImageBitmapLoader().setOptions({ imageOrientation: 'none', premultiplyAlpha: 'none' }).loadAsync(url)
      : new THREE.ImageLoader().loadAsync(url);
    return p.then((image) => { onBytes(bytes || 0); return image; });
  };
  const previewCache = new Map(), fullCache = new Map();
  const first = []; // one per texture: its first image is in
  let releaseFull;
  const fullGate = new Promise((ok) => { releaseFull = ok; });
  // an image with a preview waits for every preview before its full version is fetched
  const fullImage = (index) => {
    if (!fullCache.has(index)) {
      const im = g.images[index];
      const fetchFull = () => fetchImage(im);
      fullCache.set(index, previewOf.has(index) ? fullGate.then(fetchFull) : fetchFull());
    }
    return fullCache.get(index);
  };
  const firstImage = (index) => {
    const im = g.images[index];
    if (!im) return Promise.reject(corrupt(`manifest texture names image ${index}, which does not exist`));
    const pv = previewOf.get(index);
    if (!pv) return fullImage(index);
    if (!previewCache.has(index)) {
      previewCache.set(index, fetchImage(pv).catch(() => {
        // no preview after all: the full image at once (not behind the gate it would hold shut)
        const direct = fetchImage(im);
        fullCache.set(index, direct);
        previewOf.delete(index);
        return direct;
      }));
    }
    return previewCache.get(index);
  };
  const later = []; // full images replacing previews
  const assign = (material, slot, info, colorSpace) => {
    if (!info || info.index === undefined) return;
    const tdef = g.textures[info.index];
    if (!tdef) throw corrupt(`manifest material names texture ${info.index}, which does not exist`);
    const sampler = (g.samplers || [])[tdef.sampler] || {};
    const index = tdef.source;
    const makeTexture = (image) => {
      const tex = new THREE.Texture(image);
      tex.flipY = false;
      tex.magFilter = WEBGL_FILTERS[sampler.magFilter] || THREE.LinearFilter;
      tex.minFilter = WEBGL_FILTERS[sampler.minFilter] || THREE.LinearMipmapLinearFilter;
      tex.wrapS = WEBGL_WRAPPINGS[sampler.wrapS] || THREE.RepeatWrapping;
      tex.wrapT = WEBGL_WRAPPINGS[sampler.wrapT] || THREE.RepeatWrapping;
      tex.generateMipmaps = tex.minFilter !== THREE.NearestFilter && tex.minFilter !== THREE.LinearFilter;
      if (info.texCoord > 0) tex.channel = info.texCoord;
      const tt = info.extensions && info.extensions.KHR_texture_transform;
      if (tt) {
        if (tt.texCoord !== undefined) tex.channel = tt.texCoord;
        if (tt.offset) tex.offset.fromArray(tt.offset);
        if (tt.rotation !== undefined) tex.rotation = tt.rotation;
        if (tt.scale) tex.repeat.fromArray(tt.scale);
      }
      if (colorSpace) tex.colorSpace = colorSpace;
      tex.needsUpdate = true;
      return tex;
    };
    first.push(firstImage(index).then((image) => {
      const tex = makeTexture(image);
      tex.userData.preview = previewOf.has(index);
      material[slot] = tex;
      material.needsUpdate = true;
      if (tex.userData.preview && !previewsOnly) {
        // a texture of its own for the full image: three.js sizes a texture's GPU storage once
        later.push(fullImage(index).then((full) => {
          if (full === image || material[slot] !== tex) return;
          material[slot] = makeTexture(full);
          material.needsUpdate = true;
          tex.dispose();
        }));
      }
    }));
  };
  const materials = g.materials.map((def) => {
    const pbr = def.pbrMetallicRoughness || {};
    const mat = new THREE.MeshStandardMaterial();
    mat.name = def.name || '';
    if (Array.isArray(pbr.baseColorFactor)) {
      mat.color.setRGB(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2], THREE.LinearSRGBColorSpace);
      mat.opacity = pbr.baseColorFactor[3];
    }
    mat.metalness = pbr.metallicFactor !== undefined ? pbr.metallicFactor : 1;
    mat.roughness = pbr.roughnessFactor !== undefined ? pbr.roughnessFactor : 1;
    assign(mat, 'map', pbr.baseColorTexture, THREE.SRGBColorSpace);
    assign(mat, 'metalnessMap', pbr.metallicRoughnessTexture);
    assign(mat, 'roughnessMap', pbr.metallicRoughnessTexture);
    if (def.doubleSided === true) mat.side = THREE.DoubleSide;
    const alphaMode = def.alphaMode || 'OPAQUE';
    if (alphaMode === 'BLEND') {
      mat.transparent = true;
      mat.depthWrite = false;
    } else if (alphaMode === 'MASK') {
      mat.alphaTest = def.alphaCutoff !== undefined ? def.alphaCutoff : 0.5;
    }
    if (def.normalTexture) {
      assign(mat, 'normalMap', def.normalTexture);
      const s = def.normalTexture.scale !== undefined ? def.normalTexture.scale : 1;
      mat.normalScale.set(s, -s); // no tangents: three's derivative tangents want y flipped (as GLTFLoader)
    }
    if (def.occlusionTexture) {
      assign(mat, 'aoMap', def.occlusionTexture);
      if (def.occlusionTexture.strength !== undefined) mat.aoMapIntensity = def.occlusionTexture.strength;
    }
    if (Array.isArray(def.emissiveFactor))
      mat.emissive.setRGB(def.emissiveFactor[0], def.emissiveFactor[1], def.emissiveFactor[2], THREE.LinearSRGBColorSpace);
    assign(mat, 'emissiveMap', def.emissiveTexture, THREE.SRGBColorSpace);
    if (hasColors) mat.vertexColors = true;
    if (!hasNormals) mat.flatShading = true;
    return mat;
  });
  // triangles without a material: glTF's default material
  const fallback = new THREE.MeshStandardMaterial({ color: 0xffffff, metalness: 1, roughness: 1 });
  if (hasColors) fallback.vertexColors = true;
  if (!hasNormals) fallback.flatShading = true;
  materials.push(fallback);
  const ready = Promise.all(first);
  // the full images wait for every preview (or for a failure), so they do not compete with them
  ready.then(releaseFull, releaseFull);
  const full = ready.then(() => Promise.all(later.concat(previewsOnly ? [] : [...fullCache.values()])));
  if (first.length === 0) releaseFull();
  return { materials, ready, full };
}

// ---------------------------------------------------------------- the model

export class VeneerModel extends EventTarget {
  // url: the model URL (/v1/models/<id>), absolute or relative to the page.
  // options: fetch (a fetch function), dracoPath (folder of draco3d's decoder files),
  //   workerUrl, errorPixels (screen-space budget of update(), default 1), autoCoarsen (false),
  //   prefetch (batches fetched ahead, default 2), previews (texture the first frames with the
  //   manifest's small previews, then the full images; default true), previewsOnly (keep the
  //   previews, never fetch the full images they stand for: thumbnails; default false),
  //   decodeSliceMs (the longest a batch decodes before giving the page a turn; default 8: a
  //   32 KB batch takes about 30 ms on a desktop, several frames on a phone).
  // Events: 'base', 'progress', 'batch', 'error', and 'textures' twice: {full: false} when every
  // texture shows an image (texturesReady), {full: true} when none will change any more
  // (texturesFull)
  constructor(url, options = {}) {
    super();
    this.url = new URL(url, globalThis.location ? globalThis.location.href : undefined).href.replace(/\/+$/, '');
    this.baseUrl = this.url + '/';
    this.options = { errorPixels: 1, autoCoarsen: false, prefetch: 2, decodeSliceMs: 8, ...options };
    this.fetch = options.fetch || globalThis.fetch.bind(globalThis);
    this.dracoPath = options.dracoPath || new URL('./node_modules/draco3d/', import.meta.url).href;
    this.workerUrl = options.workerUrl || new URL('./draco-worker.js', import.meta.url).href;
    this.bytes = 0; // bytes of geometry fetched (manifest, base, batches)
    this.textureBytes = 0; // bytes of texture images fetched (previews and full images)
    this.timing = { start: 0, manifest: 0, base: 0, textures: 0, texturesFull: 0, full: 0 };
    this.manifest = null;
    this.object = null;
    this.batchesDecoded = 0;
    this.decodeYields = 0; // turns given to the page while decoding batches
    this._fetches = new Map();
    this._decodeChain = Promise.resolve();
    this._error = null;
    this._pending = null;
    // render state (core::RenderMesh), declared here so the object keeps one shape
    this.header = null; this.baseMesh = null; this.topo = null; this.rec = null; this.materials = null; this.texturesReady = null; this.texturesFull = null;
    this.totalSplits = 0; this.bounds = null; this.geometry = null; this.mesh = null;
    this.P0 = 0; this.W0 = 0; this.F0 = 0; this.P = 0; this.W = 0; this.F = 0; this.applied = 0;
    this.stride = 0; this.uvSets = 0; this.hasNormals = false; this.hasColors = false; this.Wcap = 0;
    this.vtx = null; this.vstride = 0; this.vbuf = null;
    this.index = null; this.triMat = null; this.triSlot = null; this.posValues = null;
    this.firstWedge = null; this.nextWedge = null; this.wedgePosition = null;
    this.undoPos = null; this.undoCB = null; this.undoUB = null; this.undoCorners = null; this.undoAttr = null;
    this.nUndoC = 0; this.nUndoA = 0;
    this.regions = 0; this.regionCap = null; this.regionStart = null; this.matCount = null;
    this.gpuIndex = null; this.gpuIndexAttr = null;
    this.dVtx = null; this.dIdx = null;
  }

  async _get(url, what) {
    const res = await this.fetch(url);
    if (res.status === 404 && /[?&]h=/.test(url))
      throw new VeneerError(`${what}: the model was built again since its manifest was read (HTTP 404 for ${url}); load it again`,
        { stale: true });
    if (!res.ok) throw new VeneerError(`${what}: HTTP ${res.status} from ${url}`);
    return res;
  }

  // Fetches the manifest and the base, decodes the base and builds the mesh.
  async load() {
    this.timing.start = performance.now();
    const res = await this._get(this.url, 'manifest');
    const text = await res.text();
    this.bytes += text.length;
    let manifest;
    try { manifest = JSON.parse(text); } catch (e) { throw corrupt(`manifest is not JSON: ${e.message}`); }
    if (res.status === 202 || manifest.state) throw new VeneerError(`model is ${manifest.state || 'not ready'}`);
    this.totalSplits = validateManifest(manifest);
    this.manifest = manifest;
    this.timing.manifest = performance.now() - this.timing.start;
    const baseRes = await this._get(fileUrl(manifest.base, 'url', this.baseUrl), 'base');
    const bytes = new Uint8Array(await baseRes.arrayBuffer());
    this.bytes += bytes.length;
    const h = parseBaseHeader(bytes);
    const dm = await this._dracoDecode(h.draco);
    const base = finishBase(bytes, h, dm);
    this.header = h;
    this.baseMesh = base;
    this.topo = new Topology(h, base);
    this.rec = new Record(h.stride);
    this._buildRender(h, base);
    const { materials, ready, full } = buildMaterials(manifest, this.baseUrl, !!h.colors, !!h.normals,
      this.options.previews !== false, this.options.previewsOnly === true, (n) => { this.textureBytes += n; });
    this.materials = materials;
    this.mesh.material = materials;
    this.texturesReady = ready.then(() => {
      this.timing.textures = performance.now() - this.timing.start;
      this._emit('textures', { full: false });
    });
    this.texturesReady.catch(() => {});
    this.texturesFull = full.then(() => {
      this.timing.texturesFull = performance.now() - this.timing.start;
      this._emit('textures', { full: true });
    });
    this.texturesFull.catch(() => {});
    this.timing.base = performance.now() - this.timing.start;
    this._emit('base');
    this._emit('progress');
    return this;
  }

  _dracoDecode(draco) {
    return new Promise((resolve, reject) => {
      const worker = new Worker(this.workerUrl);
      worker.onmessage = (e) => {
        worker.terminate();
        if (e.data.error) reject(corrupt(`base mesh Draco block does not decode: ${e.data.error}`));
        else resolve(e.data);
      };
      worker.onerror = (e) => {
        worker.terminate();
        reject(new VeneerError(`Draco worker failed: ${e.message || e}`));
      };
      worker.postMessage({ id: 0, draco: this.dracoPath, bytes: draco.buffer }, [draco.buffer]);
    });
  }

  // ---- render state (core::RenderMesh) ----

  _buildRender(h, base) {
    this._dirtyReset();
    const full = this.manifest.full;
    this.P0 = h.P; this.W0 = h.W; this.F0 = h.F;
    this.P = h.P; this.W = h.W; this.F = h.F;
    this.applied = 0;
    this.stride = h.stride;
    this.uvSets = h.uvSets;
    this.hasNormals = !!h.normals;
    this.hasColors = !!h.colors;
    const Pc = Math.max(full.positions, h.P), Wc = Math.max(full.wedges, h.W), Fc = Math.max(full.faces, h.F);
    this._allocVertices(Wc);
    this.index = new Uint32Array(Fc * 3);
    this.triMat = new Uint32Array(Fc);
    this.triSlot = new Uint32Array(Fc);
    this.posValues = new Float32Array(Pc * 3);
    this.firstWedge = new Uint32Array(Pc).fill(NONE);
    this.nextWedge = new Uint32Array(Wc).fill(NONE);
    this.wedgePosition = new Uint32Array(Wc);
    const n = this.totalSplits;
    this.undoPos = new Float32Array(n * 3);
    this.undoCB = new Uint32Array(n + 1);
    this.undoUB = new Uint32Array(n + 1);
    this.undoCorners = new Uint32Array(64);
    this.undoAttr = new Float32Array(64);
    this.nUndoC = 0;
    this.nUndoA = 0;
    this.posValues.set(base.positions);
    for (let w = 0; w < h.W; w++) {
      const p = base.wedgePos[w];
      const v = w * this.vstride;
      this.vtx[v] = base.positions[p * 3];
      this.vtx[v + 1] = base.positions[p * 3 + 1];
      this.vtx[v + 2] = base.positions[p * 3 + 2];
      this._writeRow(w, base.rows, w * h.stride);
    }
    for (let w = h.W; w-- > 0;) this._link(w, base.wedgePos[w]);
    this.index.set(base.indices);
    this.triMat.set(base.triMat);
    // material regions of the GPU index
    const M = this.manifest.gltf.materials.length;
    this.regions = M + 1;
    const counts = new Array(this.regions).fill(0);
    for (let t = 0; t < h.F; t++) counts[this._region(base.triMat[t])]++;
    const used = counts.filter((c) => c > 0).length;
    this.regionCap = counts.map((c) => (used <= 1 && c > 0 ? Fc
      : Math.min(Fc, Math.ceil((Fc * c) / h.F * 1.5) + 256)));
    this.matCount = new Array(this.regions).fill(0);
    this._layoutIndex(null);
    for (let t = 0; t < h.F; t++) this._placeTriangle(t);

    const geometry = new THREE.BufferGeometry();
    this.geometry = geometry;
    this._setAttributes();
    geometry.setIndex(this.gpuIndexAttr);
    this._updateGroups();
    // bounds from the base, grown by its error (the preallocated tail is zeros)
    const box = new THREE.Box3();
    const v = new THREE.Vector3();
    for (let p = 0; p < h.P; p++) box.expandByPoint(v.fromArray(base.positions, p * 3));
    const mb = this.manifest.bounds;
    const given = mb && Array.isArray(mb.min) && Array.isArray(mb.max) ? new THREE.Box3().set(
      new THREE.Vector3().fromArray(mb.min), new THREE.Vector3().fromArray(mb.max)) : null;
    // the manifest's box when it has one, else the base's (framing); culling bounds add the
    // base's error so no refinement pokes out of them
    this.bounds = given && !given.isEmpty() && given.getSize(v).lengthSq() > 0 ? given : box.clone();
    const slack = (this.manifest.base.error || 0) * this.manifest.diagonal;
    geometry.boundingBox = box.clone().union(this.bounds).expandByScalar(slack);
    geometry.boundingSphere = geometry.boundingBox.getBoundingSphere(new THREE.Sphere());
    this.mesh = new THREE.Mesh(geometry, []);
    this.mesh.name = 'veneer:' + this.manifest.id;
    this.object = this.mesh;
  }

  // One interleaved vertex buffer, core::RenderMesh's layout: per wedge x y z, then the attribute
  // row (every UV set's u v, the normal, the colour); three.js reads it through
  // InterleavedBufferAttributes.
  _allocVertices(Wc) {
    const old = this.vtx;
    this.vstride = 3 + this.stride;
    this.Wcap = Wc;
    this.vtx = new Float32Array(Wc * this.vstride);
    if (old) this.vtx.set(old.subarray(0, Math.min(old.length, this.vtx.length)));
  }

  _setAttributes() {
    const g = this.geometry;
    this.vbuf = new THREE.InterleavedBuffer(this.vtx, this.vstride).setUsage(THREE.DynamicDrawUsage);
    g.setAttribute('position', new THREE.InterleavedBufferAttribute(this.vbuf, 3, 0));
    let at = 3;
    for (let s = 0; s < this.uvSets; s++, at += 2) if (s < 4) g.setAttribute(s === 0 ? 'uv' : 'uv' + s, new THREE.InterleavedBufferAttribute(this.vbuf, 2, at));
    if (this.hasNormals) { g.setAttribute('normal', new THREE.InterleavedBufferAttribute(this.vbuf, 3, at)); at += 3; }
    if (this.hasColors) g.setAttribute('color', new THREE.InterleavedBufferAttribute(this.vbuf, 4, at));
  }

  _region(mat) { return mat === NONE || mat >= this.regions - 1 ? this.regions - 1 : mat; }

  // (Re)lays out the GPU index: regions back to back with their capacities.
  _layoutIndex(old) {
    this.regionStart = [];
    let at = 0;
    for (let m = 0; m < this.regions; m++) { this.regionStart.push(at); at += this.regionCap[m]; }
    const gpu = new Uint32Array(at * 3);
    if (old) for (let m = 0; m < this.regions; m++)
      gpu.set(old.gpu.subarray(old.start[m] * 3, (old.start[m] + this.matCount[m]) * 3), this.regionStart[m] * 3);
    this.gpuIndex = gpu;
    this.gpuIndexAttr = new THREE.BufferAttribute(gpu, 1).setUsage(THREE.DynamicDrawUsage);
    if (this.geometry) {
      this.geometry.setIndex(this.gpuIndexAttr);
      this._updateGroups();
    }
  }

  _placeTriangle(t) {
    const m = this._region(this.triMat[t]);
    if (this.matCount[m] >= this.regionCap[m]) {
      const old = { gpu: this.gpuIndex, start: this.regionStart };
      this.regionCap[m] = Math.max(this.regionCap[m] * 2, 256);
      this._layoutIndex(old);
    }
    const slot = this.matCount[m]++;
    this.triSlot[t] = slot;
    const g = (this.regionStart[m] + slot) * 3;
    this.gpuIndex[g] = this.index[t * 3];
    this.gpuIndex[g + 1] = this.index[t * 3 + 1];
    this.gpuIndex[g + 2] = this.index[t * 3 + 2];
    this._dirty(this.dIdx, g);
  }

  _updateGroups() {
    const g = this.geometry;
    g.clearGroups();
    let end = 0;
    for (let m = 0; m < this.regions; m++) {
      g.addGroup(this.regionStart[m] * 3, this.matCount[m] * 3, m);
      if (this.matCount[m]) end = (this.regionStart[m] + this.matCount[m]) * 3;
    }
    g.setDrawRange(0, end);
  }

  _writeRow(w, src, off) {
    const v = this.vtx, at = w * this.vstride + 3, n = this.stride;
    for (let k = 0; k < n; k++) v[at + k] = src[off + k];
  }
  _readRow(w, dst, off) {
    const v = this.vtx, at = w * this.vstride + 3, n = this.stride;
    for (let k = 0; k < n; k++) dst[off + k] = v[at + k];
  }

  _link(w, p) {
    this.nextWedge[w] = this.firstWedge[p];
    this.firstWedge[p] = w;
    this.wedgePosition[w] = p;
  }
  _unlink(w) {
    const p = this.wedgePosition[w];
    if (this.firstWedge[p] === w) { this.firstWedge[p] = this.nextWedge[w]; return; }
    let at = this.firstWedge[p];
    while (this.nextWedge[at] !== w) at = this.nextWedge[at];
    this.nextWedge[at] = this.nextWedge[w];
  }
  _setXyz(w, x, y, z) {
    const v = w * this.vstride;
    this.vtx[v] = x; this.vtx[v + 1] = y; this.vtx[v + 2] = z;
    this._dirty(this.dVtx, w);
  }
  _movePosition(p, x, y, z) {
    this.posValues[p * 3] = x; this.posValues[p * 3 + 1] = y; this.posValues[p * 3 + 2] = z;
    for (let w = this.firstWedge[p]; w !== NONE; w = this.nextWedge[w]) this._setXyz(w, x, y, z);
  }
  _setCorner(c, w) {
    this.index[c] = w;
    const t = (c / 3) | 0;
    const g = (this.regionStart[this._region(this.triMat[t])] + this.triSlot[t]) * 3 + (c - t * 3);
    this.gpuIndex[g] = w;
    this._dirty(this.dIdx, g);
  }

  // dirty blocks of 64 elements per buffer, turned into addUpdateRange calls by _flush()
  _dirtyReset() {
    const mk = () => ({ mark: new Uint8Array(0), list: [] });
    this.dVtx = mk();
    this.dIdx = mk();
  }
  _dirty(d, i) {
    const b = i >> BLOCK;
    if (b >= d.mark.length) d.mark = grow(d.mark, b + 1);
    if (!d.mark[b]) { d.mark[b] = 1; d.list.push(b); }
  }
  _flush() {
    // blocks of 64 items (vertices or indices) -> merged element ranges
    const ranges = (d, itemSize, buffer) => {
      if (!d.list.length) return;
      d.list.sort((a, b) => a - b);
      const n = buffer.array.length;
      let i = 0;
      while (i < d.list.length) {
        let j = i;
        while (j + 1 < d.list.length && d.list[j + 1] === d.list[j] + 1) j++;
        const start = (d.list[i] << BLOCK) * itemSize, count = Math.min(((d.list[j] - d.list[i] + 1) << BLOCK) * itemSize, n - start);
        if (count > 0) buffer.addUpdateRange(start, count);
        i = j + 1;
      }
      for (const b of d.list) d.mark[b] = 0;
      d.list.length = 0;
      buffer.needsUpdate = true;
    };
    ranges(this.dVtx, this.vstride, this.vbuf);
    ranges(this.dIdx, 1, this.gpuIndexAttr);
    this._updateGroups();
  }

  // Capacity for the level after `k` splits (when the manifest undercounted).
  _ensureCapacity(k) {
    const W = this.W0 + this.rec.wedgesBefore(k), F = this.F0 + this.rec.trisBefore(k), P = this.P0 + k;
    if (W > this.Wcap) {
      const Wc = Math.max(W, this.Wcap * 2);
      this._allocVertices(Wc);
      this.nextWedge = grow(this.nextWedge, Wc);
      this.wedgePosition = grow(this.wedgePosition, Wc);
      this._setAttributes();
    }
    if (F * 3 > this.index.length) {
      const Fc = Math.max(F, this.index.length / 1.5);
      this.index = grow(this.index, Fc * 3);
      this.triMat = grow(this.triMat, Fc);
      this.triSlot = grow(this.triSlot, Fc);
    }
    if (P * 3 > this.posValues.length) {
      const n = this.posValues.length / 3;
      this.posValues = grow(this.posValues, Math.max(P, n * 2) * 3);
      const fw = new Uint32Array(this.posValues.length / 3).fill(NONE);
      fw.set(this.firstWedge);
      this.firstWedge = fw;
    }
  }

  // Applies decoded splits [this.applied, k1) (core::refine), in one function over locals: the
  // client's hot loop. Region capacities and dirty marks are sized first, so nothing reallocates
  // inside it. A split that names an index out of range throws before it changes anything.
  _applyRange(k1) {
    const R = this.rec, off = R.sOff, stride = this.stride;
    const k0 = this.applied;
    if (k1 <= k0) return;
    // per-region triangles this range appends
    const add = new Array(this.regions).fill(0);
    for (let i = off[k0 * 10 + 2], e = R.trisBefore(k1); i < e; i++) add[this._region(R.ntMat[i])]++;
    let relayout = false;
    for (let m = 0; m < this.regions; m++)
      if (this.matCount[m] + add[m] > this.regionCap[m]) {
        this.regionCap[m] = Math.max(this.regionCap[m] * 2, this.matCount[m] + add[m], 256);
        relayout = true;
      }
    if (relayout) this._layoutIndex({ gpu: this.gpuIndex, start: this.regionStart });
    const dV = this.dVtx, dI = this.dIdx;
    dV.mark = grow(dV.mark, (this.Wcap >> BLOCK) + 1);
    dI.mark = grow(dI.mark, (this.gpuIndex.length >> BLOCK) + 1);
    const pm = dV.mark, pl = dV.list, im = dI.mark, il = dI.list;
    this.undoCorners = grow(this.undoCorners, this.nUndoC + (R.sOff[(k1 - 1) * 10 + 5] - off[k0 * 10 + 4]));
    this.undoAttr = grow(this.undoAttr, this.nUndoA + (R.sOff[(k1 - 1) * 10 + 7] - off[k0 * 10 + 6]) * stride);
    const vtx = this.vtx, vs = this.vstride, posValues = this.posValues, first = this.firstWedge, next = this.nextWedge, wpos = this.wedgePosition;
    const index = this.index, triMat = this.triMat, triSlot = this.triSlot, gpu = this.gpuIndex;
    const regionStart = this.regionStart, matCount = this.matCount, lastRegion = this.regions - 1;
    const undoPos = this.undoPos, undoCB = this.undoCB, undoUB = this.undoUB, undoCorners = this.undoCorners, undoAttr = this.undoAttr;
    const sVertex = R.sVertex, sp = R.sPos, nwPos = R.nwPos, nwAttr = R.nwAttr, ntWedge = R.ntWedge, ntMat = R.ntMat;
    const mcCorner = R.mcCorner, mcWedge = R.mcWedge, upWedge = R.upWedge, upAttr = R.upAttr, mvWedge = R.mvWedge;
    let P = this.P, W = this.W, F = this.F, nUC = this.nUndoC, nUA = this.nUndoA;
    const region = (m) => (m >= lastRegion ? lastRegion : m); // NONE (2^32 - 1) lands in the last
    const setXyz = (w, x, y, z) => {
      const v = w * vs;
      vtx[v] = x; vtx[v + 1] = y; vtx[v + 2] = z;
      const b = w >> BLOCK;
      if (!pm[b]) { pm[b] = 1; pl.push(b); }
    };
    const writeRow = (w, src, o) => { // xyz's block is marked already by setXyz or here
      const v = w * vs + 3;
      for (let j = 0; j < stride; j++) vtx[v + j] = src[o + j];
      const b = w >> BLOCK;
      if (!pm[b]) { pm[b] = 1; pl.push(b); }
    };
    const setGpu = (f, k, w) => {
      const g = (regionStart[region(triMat[f])] + triSlot[f]) * 3 + k;
      gpu[g] = w;
      const b = g >> BLOCK;
      if (!im[b]) { im[b] = 1; il.push(b); }
    };
    try {
      for (let k = k0; k < k1; k++) {
        const o = k * 10;
        const wb = off[o], we = off[o + 1], tb = off[o + 2], te = off[o + 3], cb = off[o + 4], ce = off[o + 5];
        const ub = off[o + 6], ue = off[o + 7], mb = off[o + 8], me = off[o + 9];
        const s = sVertex[k];
        // the checks of split_is_valid
        const Pa = P + 1, Wa = W + (we - wb), Fa3 = (F + (te - tb)) * 3;
        let ok = s < P;
        for (let i = wb; ok && i < we; i++) ok = nwPos[i] < Pa;
        for (let i = tb * 3; ok && i < te * 3; i++) ok = ntWedge[i] < Wa;
        for (let i = cb; ok && i < ce; i++) ok = mcCorner[i] < Fa3 && mcWedge[i] < Wa;
        for (let i = ub; ok && i < ue; i++) ok = upWedge[i] < W;
        for (let i = mb; ok && i < me; i++) ok = mvWedge[i] < W;
        if (!ok) throw corrupt(`split ${k} names an index out of range`);
        const po = k * 6;
        undoPos[k * 3] = posValues[s * 3];
        undoPos[k * 3 + 1] = posValues[s * 3 + 1];
        undoPos[k * 3 + 2] = posValues[s * 3 + 2];
        undoCB[k] = nUC;
        undoUB[k] = nUA;
        // 1. s moves, t appears
        const sx = sp[po], sy = sp[po + 1], sz = sp[po + 2];
        posValues[s * 3] = sx; posValues[s * 3 + 1] = sy; posValues[s * 3 + 2] = sz;
        for (let w = first[s]; w !== NONE; w = next[w]) setXyz(w, sx, sy, sz);
        const t = P++;
        const tx = sp[po + 3], ty = sp[po + 4], tz = sp[po + 5];
        posValues[t * 3] = tx; posValues[t * 3 + 1] = ty; posValues[t * 3 + 2] = tz;
        first[t] = NONE;
        // 2. new wedges
        for (let i = wb; i < we; i++) {
          const w = W++, p = nwPos[i];
          next[w] = first[p]; first[p] = w; wpos[w] = p;
          setXyz(w, posValues[p * 3], posValues[p * 3 + 1], posValues[p * 3 + 2]);
          if (stride) writeRow(w, nwAttr, i * stride);
        }
        // 3. wedge moves
        for (let i = mb; i < me; i++) {
          const w = mvWedge[i], p = wpos[w];
          if (first[p] === w) first[p] = next[w];
          else {
            let at = first[p];
            while (next[at] !== w) at = next[at];
            next[at] = next[w];
          }
          next[w] = first[t]; first[t] = w; wpos[w] = t;
          setXyz(w, tx, ty, tz);
        }
        // 4. wedge updates
        for (let i = ub; i < ue; i++) {
          const w = upWedge[i];
          const v = w * vs + 3;
          for (let j = 0; j < stride; j++) undoAttr[nUA + j] = vtx[v + j];
          nUA += stride;
          writeRow(w, upAttr, i * stride);
        }
        // 5. new triangles
        for (let i = tb; i < te; i++) {
          const f = F++;
          const w0 = ntWedge[i * 3], w1 = ntWedge[i * 3 + 1], w2 = ntWedge[i * 3 + 2];
          index[f * 3] = w0; index[f * 3 + 1] = w1; index[f * 3 + 2] = w2;
          const mat = ntMat[i];
          triMat[f] = mat;
          const m = region(mat);
          const slot = matCount[m]++;
          triSlot[f] = slot;
          const g = (regionStart[m] + slot) * 3;
          gpu[g] = w0; gpu[g + 1] = w1; gpu[g + 2] = w2;
          let b = g >> BLOCK;
          if (!im[b]) { im[b] = 1; il.push(b); }
          b = (g + 2) >> BLOCK;
          if (!im[b]) { im[b] = 1; il.push(b); }
        }
        // 6. moved corners
        for (let i = cb; i < ce; i++) {
          const c = mcCorner[i], w = mcWedge[i];
          undoCorners[nUC++] = index[c];
          index[c] = w;
          const f = (c / 3) | 0;
          setGpu(f, c - f * 3, w);
        }
        this.applied = k + 1;
        this.P = P; this.W = W; this.F = F; this.nUndoC = nUC; this.nUndoA = nUA;
      }
    } finally {
      this.P = P; this.W = W; this.F = F; this.nUndoC = nUC; this.nUndoA = nUA;
    }
  }

  // Undoes the last applied split (core::coarsen for one split).
  _undoSplit() {
    const R = this.rec, k = --this.applied, o = k * 10, off = R.sOff, stride = this.stride;
    const wb = off[o], we = off[o + 1], tb = off[o + 2], te = off[o + 3], cb = off[o + 4], ce = off[o + 5];
    const ub = off[o + 6], ue = off[o + 7], mb = off[o + 8], me = off[o + 9];
    const s = R.sVertex[k], cBegin = this.undoCB[k], uBegin = this.undoUB[k];
    for (let i = ce; i-- > cb;) this._setCorner(R.mcCorner[i], this.undoCorners[cBegin + (i - cb)]);
    this.nUndoC = cBegin;
    for (let i = te; i-- > tb;) {
      const f = --this.F;
      this.matCount[this._region(this.triMat[f])]--;
    }
    for (let i = ue; i-- > ub;) {
      const w = R.upWedge[i];
      this._writeRow(w, this.undoAttr, uBegin + (i - ub) * stride);
      this._dirty(this.dVtx, w);
    }
    this.nUndoA = uBegin;
    for (let i = me; i-- > mb;) {
      const w = R.mvWedge[i];
      this._unlink(w);
      this._link(w, s);
      this._setXyz(w, this.posValues[s * 3], this.posValues[s * 3 + 1], this.posValues[s * 3 + 2]);
    }
    for (let w = this.W; w-- > this.W - (we - wb);) this._unlink(w);
    this.W -= we - wb;
    this.P--;
    this._movePosition(s, this.undoPos[k * 3], this.undoPos[k * 3 + 1], this.undoPos[k * 3 + 2]);
  }

  // ---- public API ----

  get splits() { return this.applied; }
  get decodedSplits() { return this.rec ? this.rec.splits : 0; }
  get faces() { return this.F; }
  get wedges() { return this.W; }

  // Shows base + the first k splits (k <= decodedSplits), refining or coarsening in place.
  setSplits(k) {
    if (!this.rec) throw new VeneerError('load() first');
    k = Math.max(0, Math.min(k, this.rec.splits));
    if (k > this.applied) {
      this._ensureCapacity(k);
      this._applyRange(k);
    } else {
      while (this.applied > k) this._undoSplit();
    }
    this._flush();
    if (this.applied === this.totalSplits && !this.timing.full) this.timing.full = performance.now() - this.timing.start;
    this._emit('progress');
    return this.applied;
  }

  // Fetches (in order, `prefetch` ahead) and decodes batches up to `count` batches in all.
  fetchBatches(count) {
    count = Math.min(count, this.manifest.batches.length);
    const want = (k) => {
      if (!this._fetches.has(k)) {
        const b = this.manifest.batches[k];
        this._fetches.set(k, this._get(fileUrl(b, 'url', this.baseUrl), `batch ${k}`)
          .then((r) => r.arrayBuffer()).then((a) => new Uint8Array(a)));
      }
      return this._fetches.get(k);
    };
    let chain = this._decodeChain;
    for (let k = 0; k < count; k++) {
      chain = chain.then(async () => {
        if (k < this.batchesDecoded) return;
        for (let j = k; j < Math.min(count, k + 1 + this.options.prefetch); j++) want(j);
        const bytes = await want(k);
        if (k < this.batchesDecoded) return;
        const b = this.manifest.batches[k];
        if (bytes.length !== b.bytes) throw corrupt(`batch ${k} has ${bytes.length} bytes, the manifest says ${b.bytes}`);
        this.bytes += bytes.length;
        const n = await this._decodeInSlices(bytes);
        if (n !== b.splits) {
          this.topo.failed = `batch ${k} has ${n} splits, the manifest says ${b.splits}`;
          throw corrupt(this.topo.failed);
        }
        this._fetches.delete(k);
        this.batchesDecoded = k + 1;
        this._emit('batch', { batch: k });
      });
    }
    this._decodeChain = chain.catch((e) => { this._error = e; this._emit('error', { error: e }); });
    return chain;
  }

  // Decodes a batch, giving the page a turn whenever options.decodeSliceMs have passed (checked
  // every 64 splits), so that a large batch does not hold up rendering and input; its splits
  // become visible together when the last one is decoded.
  async _decodeInSlices(bytes) {
    const it = decodeBatchSteps(bytes, this.topo, this.rec, 64);
    let t0 = performance.now();
    for (;;) {
      const step = it.next();
      if (step.done) return step.value;
      if (performance.now() - t0 >= this.options.decodeSliceMs) {
        this.decodeYields++;
        await yieldToPage();
        t0 = performance.now();
      }
    }
  }

  // Decodes from bytes already at hand (tests, benches, a stream of concatenated batches); not
  // while fetchBatches is decoding.
  decodeBatchBytes(bytes) {
    const n = decodeBatch(bytes, this.topo, this.rec);
    this.batchesDecoded++;
    this.bytes += bytes.length;
    return n;
  }

  // Relative error (of the diagonal) of the mesh with k splits applied.
  errorAt(k) {
    if (k >= this.totalSplits) return 0;
    if (k < this.rec.splits) return this.rec.sError[k];
    // not decoded yet: the manifest's error of the batch before k's
    const bs = this.manifest.batches;
    let e = this.manifest.base.error;
    for (const b of bs) { if (b.first_split + b.splits <= k) e = b.error; }
    return e;
  }

  // Screen-space size in pixels of a relative error for `camera` over a viewport `height` px tall.
  pixelsPerError(camera, height) {
    const sphere = this.mesh.geometry.boundingSphere.clone().applyMatrix4(this.mesh.matrixWorld);
    const diag = this.manifest.diagonal * this.mesh.matrixWorld.getMaxScaleOnAxis();
    if (camera.isOrthographicCamera) return (diag * height * camera.zoom) / (camera.top - camera.bottom);
    const camPos = new THREE.Vector3().setFromMatrixPosition(camera.matrixWorld);
    const dist = Math.max(camPos.distanceTo(sphere.center) - sphere.radius, camera.near);
    return (diag * height) / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2) * dist);
  }
  errorPixels(camera, height) { return this.errorAt(this.applied) * this.pixelsPerError(camera, height); }

  // Splits needed: {splits} | {faces} (largest level with at most that many) | {level: name} |
  // {pixels, camera, height} (smallest level whose error is under `pixels`). Returns
  // {splits, batches} where batches is how many batches that needs (by the manifest), and
  // exact = false when the answer depends on batches not decoded yet.
  plan(target) {
    const m = this.manifest, bs = m.batches;
    const batchesFor = (k) => { let n = 0; while (n < bs.length && bs[n].first_split < k) n++; return n; };
    if (target.level !== undefined) {
      const lv = m.levels.find((l) => l.name === target.level);
      if (!lv) throw new VeneerError(`no level ${target.level}`);
      target = { splits: lv.splits };
    }
    if (target.splits !== undefined) {
      const k = Math.max(0, Math.min(target.splits, this.totalSplits));
      return { splits: k, batches: batchesFor(k), exact: true };
    }
    if (target.faces !== undefined) {
      // batches whose first split may keep faces <= target: all whose start has faces <= target
      let n = 0;
      while (n < bs.length && (n === 0 ? m.base.faces : bs[n - 1].faces) < target.faces) n++;
      if (n > this.batchesDecoded) return { splits: null, batches: n, exact: false };
      let lo = 0, hi = this.rec.splits; // largest k with faces(k) <= target
      while (lo < hi) {
        const mid = (lo + hi + 1) >> 1;
        if (this.F0 + this.rec.trisBefore(mid) <= target.faces) lo = mid; else hi = mid - 1;
      }
      return { splits: lo, batches: n, exact: true };
    }
    if (target.pixels !== undefined) {
      const ppe = this.pixelsPerError(target.camera, target.height);
      const limit = target.pixels / ppe;
      let n = 0;
      while (n < bs.length && (n === 0 ? m.base.error : bs[n - 1].error) > limit) n++;
      if (n > this.batchesDecoded) return { splits: null, batches: n, exact: false };
      let lo = 0, hi = this.rec.splits; // smallest k with errorAt(k) <= limit
      while (lo < hi) {
        const mid = (lo + hi) >> 1;
        if (this.errorAt(mid) <= limit) hi = mid; else lo = mid + 1;
      }
      return { splits: lo, batches: n, exact: true };
    }
    throw new VeneerError('refineTo needs splits, faces, level or pixels');
  }

  // Fetches what the target needs and shows it (refining or coarsening). Resolves to the splits.
  async refineTo(target) {
    let p = this.plan(target);
    if (!p.exact || p.batches > this.batchesDecoded) {
      await this.fetchBatches(p.batches);
      p = this.plan(target);
    }
    return this.setSplits(p.splits);
  }

  // Per frame: keeps the screen-space error under options.errorPixels, fetching batches as needed
  // (without waiting), coarsening only with options.autoCoarsen.
  update(camera, height) {
    if (!this.rec || this._error) return;
    camera.updateMatrixWorld();
    const p = this.plan({ pixels: this.options.errorPixels, camera, height });
    if (p.batches > this.batchesDecoded && !this._pending) {
      this._pending = this.fetchBatches(p.batches).finally(() => { this._pending = null; }).catch(() => {});
    }
    const k = p.exact ? p.splits : this.rec.splits;
    if (k > this.applied || (this.options.autoCoarsen && k < this.applied)) this.setSplits(k);
  }

  // FNV-1a 32 of the index buffer (u32, wire order) then the vertex buffer interleaved as
  // core::RenderMesh (xyz, then the attribute row; one vertex per wedge), as lod_hash prints.
  hash() {
    const F = this.F, W = this.W;
    const hi = fnv1a32(new Uint8Array(this.index.buffer, 0, F * 12));
    const vb = new Uint8Array(this.vtx.buffer, 0, W * this.vstride * 4);
    const h = fnv1a32(vb, hi);
    const hex = (x) => x.toString(16).padStart(8, '0');
    return { splits: this.applied, faces: F, wedges: W, hash: hex(h), index: hex(hi), vertex: hex(fnv1a32(vb)) };
  }

  progress() {
    return { splits: this.applied, totalSplits: this.totalSplits, faces: this.F, wedges: this.W, bytes: this.bytes,
      batches: this.batchesDecoded, error: this.errorAt(this.applied), textureBytes: this.textureBytes,
      texturesFull: this.timing.texturesFull > 0, timing: { ...this.timing } };
  }

  _emit(type, extra = {}) {
    this.dispatchEvent(new CustomEvent(type, { detail: { ...this.progress(), ...extra } }));
  }

  dispose() {
    if (this.geometry) this.geometry.dispose();
    for (const m of this.materials || []) {
      for (const k of ['map', 'normalMap', 'roughnessMap', 'metalnessMap', 'aoMap', 'emissiveMap']) if (m[k]) m[k].dispose();
      m.dispose();
    }
  }
}

// For tests and benches.
export const internal = { RangeDecoder, Grid, parseBaseHeader, finishBase, decodeBatch, decodeBatchSteps, Topology, Record, validateManifest };
