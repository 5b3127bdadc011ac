// Validates glTF/GLB files with the Khronos glTF validator; exits 1 if any has an error.
// usage: node validate_gltf.mjs FILE...
import { createRequire } from 'node:module';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '../../web/package.json'));
const validator = require('gltf-validator');

let failed = 0;
for (const file of process.argv.slice(2)) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    externalResourceFunction: (uri) =>
      readFile(path.join(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  const { numErrors, numWarnings } = report.issues;
  console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings`);
  if (numErrors > 0) {
    failed++;
    for (const m of report.issues.messages.filter((m) => m.severity === 0).slice(0, 10))
      console.log(`  ${m.code} ${m.pointer ?? ''} ${m.message}`);
  }
}
process.exit(failed ? 1 : 0);
