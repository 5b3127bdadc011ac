// Draws the peer bench's results (docs/bench/peers.md, "## Results") as small multiples: one
// panel per model, RMS against faces out (both log scales), one mark per method and ratio, the
// Veneer default mode's results (at the target and at the peers' face counts) joined by a line.
// Lower and further left is better; the dashed lines are the 50%, 20% and 10% targets.
// usage: node tests/bench/peer_plot.mjs PEERS.md OUT.svg [--lit]
import fs from 'node:fs';

const args = process.argv.slice(2);
const lit = args.includes('--lit');
const [input, output] = args.filter((a) => a !== '--lit');
if (!input || !output) {
  console.error('usage: node tests/bench/peer_plot.mjs PEERS.md OUT.svg [--lit]');
  process.exit(2);
}

// the Results table: | model | ratio | method | faces in | target | faces out | seconds | unlit | lit |
const text = fs.readFileSync(input, 'utf8');
const start = text.indexOf('## Results');
if (start < 0) {
  console.error(`peer_plot: ${input} has no "## Results" section`);
  process.exit(1);
}
const rows = [];
for (const line of text.slice(start).split('\n').slice(1)) {
  if (line.startsWith('## ')) break;
  const c = line.split('|').map((s) => s.trim());
  if (c.length < 10 || c[1] === 'model' || c[1].startsWith('---')) continue;
  const faces = Number(c[6]), rms = Number(lit ? c[9] : c[8]), ratio = Number(c[2]);
  if (!(faces > 0) || !Number.isFinite(rms) || ratio >= 1) continue;  // failed runs, the bridge round trip
  rows.push({ model: c[1], ratio, method: c[3], facesIn: Number(c[4]), target: Number(c[5]), faces, rms });
}
if (rows.length === 0) {
  console.error(`peer_plot: no result rows in ${input}`);
  process.exit(1);
}

// method -> how it is drawn; the matched rows are Veneer's default mode too
const styles = [
  { test: (m) => m === 'veneer' || m.endsWith('(matched)'), key: 'veneer', label: 'Veneer (default mode)', color: '#c0392b', shape: 'circle', fill: true },
  { test: (m) => m === 'veneer --paper', key: 'paper', label: 'Veneer --paper', color: '#c0392b', shape: 'square', fill: false },
  { test: (m) => m.startsWith('gltfpack') && m.includes('-sv'), key: 'gltfpack-sv', label: 'gltfpack -sv -sp', color: '#1f5fa8', shape: 'diamond', fill: true },
  { test: (m) => m.startsWith('gltfpack'), key: 'gltfpack', label: 'gltfpack', color: '#1f5fa8', shape: 'triangle', fill: false },
  { test: (m) => m.startsWith('MeshLab'), key: 'meshlab', label: 'MeshLab QECD (texture)', color: '#2e8b57', shape: 'circle', fill: false },
  { test: (m) => m.includes('seams locked'), key: 'om-locked', label: 'OpenMesh (seams locked)', color: '#777777', shape: 'triangle', fill: true },
  { test: (m) => m.includes('split seams'), key: 'om-split', label: 'OpenMesh (split seams)', color: '#777777', shape: 'square', fill: true },
];
const styleOf = (m) => styles.find((s) => s.test(m));  // undefined: not drawn (e.g. --drop-parts-below)

const models = [...new Set(rows.map((r) => r.model))];
const cols = 4, pw = 300, ph = 230, ml = 46, mr = 30, mt = 26, mb = 34, legendH = 58;
const width = cols * pw, height = legendH + Math.ceil(models.length / cols) * ph;
const esc = (s) => s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');
const out = [];
out.push(`<svg xmlns="http://www.w3.org/2000/svg" width="${width}" height="${height}" viewBox="0 0 ${width} ${height}" font-family="sans-serif" font-size="11">`);
out.push(`<rect width="${width}" height="${height}" fill="white"/>`);

function mark(s, x, y, r = 4) {
  const f = s.fill ? s.color : 'white';
  const a = `fill="${f}" stroke="${s.color}" stroke-width="1.5"`;
  if (s.shape === 'circle') return `<circle cx="${x.toFixed(1)}" cy="${y.toFixed(1)}" r="${r}" ${a}/>`;
  if (s.shape === 'square') return `<rect x="${(x - r).toFixed(1)}" y="${(y - r).toFixed(1)}" width="${2 * r}" height="${2 * r}" ${a}/>`;
  if (s.shape === 'diamond') return `<path d="M${x.toFixed(1)} ${(y - r - 1).toFixed(1)}l${r + 1} ${r + 1}l${-r - 1} ${r + 1}l${-r - 1} ${-r - 1}z" ${a}/>`;
  return `<path d="M${x.toFixed(1)} ${(y - r - 1).toFixed(1)}l${r + 1} ${2 * r + 1}h${-2 * r - 2}z" ${a}/>`;
}

// legend
const title = `RMS luma (${lit ? 'lit' : 'unlit'}, 0-255, 10 views) against faces out, per model: lower and further left is better`;
out.push(`<text x="10" y="18" font-size="13" font-weight="bold">${esc(title)}</text>`);
styles.forEach((s, i) => {
  const x = 16 + (i % 4) * 290, y = 36 + Math.floor(i / 4) * 16;
  out.push(mark(s, x, y - 4));
  out.push(`<text x="${x + 10}" y="${y}">${esc(s.label)}</text>`);
});

const log = Math.log10;
models.forEach((model, i) => {
  const ox = (i % cols) * pw, oy = legendH + Math.floor(i / cols) * ph;
  const mine = rows.filter((r) => r.model === model && styleOf(r.method));
  const fx = mine.map((r) => r.faces).concat(mine.map((r) => Math.round(r.ratio * r.facesIn))), fy = mine.map((r) => Math.max(r.rms, 0.01));
  let x0 = log(Math.min(...fx)) - 0.05, x1 = log(Math.max(...fx)) + 0.05;
  let y0 = Math.floor(log(Math.min(...fy)) * 2) / 2, y1 = Math.ceil(log(Math.max(...fy)) * 2) / 2;
  if (y1 - y0 < 1) y1 = y0 + 1;
  const X = (f) => ox + ml + ((log(f) - x0) / (x1 - x0)) * (pw - ml - mr);
  const Y = (v) => oy + mt + (1 - (log(Math.max(v, 0.01)) - y0) / (y1 - y0)) * (ph - mt - mb);
  out.push(`<text x="${ox + ml}" y="${oy + 16}" font-weight="bold">${esc(model)}</text>`);
  out.push(`<rect x="${ox + ml}" y="${oy + mt}" width="${pw - ml - mr}" height="${ph - mt - mb}" fill="none" stroke="#999"/>`);
  // y ticks at 1, 2, 5 x 10^k
  for (let k = Math.floor(y0); k <= Math.ceil(y1); ++k)
    for (const m of [1, 2, 5]) {
      const v = m * 10 ** k;
      if (log(v) < y0 - 1e-9 || log(v) > y1 + 1e-9) continue;
      const y = Y(v);
      out.push(`<line x1="${ox + ml}" x2="${ox + pw - mr}" y1="${y.toFixed(1)}" y2="${y.toFixed(1)}" stroke="#eee"/>`);
      out.push(`<text x="${ox + ml - 4}" y="${(y + 4).toFixed(1)}" text-anchor="end">${v >= 1 ? v : v.toPrecision(1)}</text>`);
    }
  // the targets (ratio x faces in), labelled with their ratio
  const targets = [...new Map(mine.map((r) => [r.ratio, Math.round(r.ratio * r.facesIn)])).entries()];
  for (const [ratio, target] of targets) {
    const x = X(target);
    out.push(`<line x1="${x.toFixed(1)}" x2="${x.toFixed(1)}" y1="${oy + mt}" y2="${oy + ph - mb}" stroke="#bbb" stroke-dasharray="3,3"/>`);
    out.push(`<text x="${x.toFixed(1)}" y="${oy + ph - mb + 13}" text-anchor="middle">${target} (${Math.round(ratio * 100)}%)</text>`);
  }
  out.push(`<text x="${ox + (pw + ml) / 2}" y="${oy + ph - 6}" text-anchor="middle" fill="#555">faces out (log)</text>`);
  // Veneer's default-mode curve: one point per face count (the best there, ratios merged)
  const veneer = new Map();
  for (const r of mine.filter((r) => styleOf(r.method).key === 'veneer'))
    if (!veneer.has(r.faces) || veneer.get(r.faces) > r.rms) veneer.set(r.faces, r.rms);
  const curve = [...veneer.entries()].sort((a, b) => a[0] - b[0]);
  if (curve.length > 1)
    out.push(`<polyline fill="none" stroke="#c0392b" stroke-width="1.5" points="${curve.map(([f, v]) => `${X(f).toFixed(1)},${Y(v).toFixed(1)}`).join(' ')}"/>`);
  // peers first, Veneer on top
  const order = [...mine].sort((a, b) => (styleOf(a.method).key === 'veneer') - (styleOf(b.method).key === 'veneer'));
  for (const r of order) {
    const s = styleOf(r.method);
    out.push(`<g><title>${esc(`${r.method}, ratio ${r.ratio}: ${r.faces} faces, RMS ${r.rms}`)}</title>${mark(s, X(r.faces), Y(r.rms), s.key === 'veneer' ? 3 : 4)}</g>`);
  }
});
out.push('</svg>');
fs.writeFileSync(output, out.join('\n') + '\n');
console.log(`peer_plot: ${models.length} models, ${rows.length} results -> ${output}`);
