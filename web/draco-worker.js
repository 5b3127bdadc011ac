// Decodes the Draco block of a Veneer base (proto/FORMAT.md section 3) with npm's draco3d, off the
// main thread. A classic worker: draco3d's decoder is a plain script that defines
// DracoDecoderModule. Sequential connectivity keeps point i = wedge i and face j = triangle j.
//
// in:  {id, draco: URL of the draco3d folder, bytes: ArrayBuffer}
// out: {id, points, faces, indices: Uint32Array(3 * faces),
//       attributes: [{type, components, values: Float32Array(components * points)}, ...] in
//       attribute index order} or {id, error}
'use strict';

let modulePromise = null;

function loadModule(folder) {
  if (!modulePromise) {
    modulePromise = (async () => {
      importScripts(folder + 'draco_decoder_nodejs.js');
      const response = await fetch(folder + 'draco_decoder.wasm');
      if (!response.ok) throw new Error('cannot fetch draco_decoder.wasm: HTTP ' + response.status);
      const wasmBinary = await response.arrayBuffer();
      // eslint-disable-next-line no-undef
      return DracoDecoderModule({ wasmBinary });
    })();
  }
  return modulePromise;
}

function decode(draco, bytes) {
  const decoder = new draco.Decoder();
  const mesh = new draco.Mesh();
  try {
    const type = decoder.GetEncodedGeometryType(bytes);
    if (type !== draco.TRIANGULAR_MESH) throw new Error('the Draco block is not a triangle mesh');
    const status = decoder.DecodeArrayToMesh(bytes, bytes.byteLength, mesh);
    if (!status.ok() || mesh.ptr === 0) throw new Error('the Draco block does not decode: ' + status.error_msg());
    const points = mesh.num_points(), faces = mesh.num_faces();
    const faceBytes = faces * 12;
    const fptr = draco._malloc(faceBytes);
    let indices;
    try {
      decoder.GetTrianglesUInt32Array(mesh, faceBytes, fptr);
      indices = new Uint32Array(draco.HEAPU32.buffer, fptr, faces * 3).slice();
    } finally {
      draco._free(fptr);
    }
    const attributes = [];
    const n = mesh.num_attributes();
    for (let i = 0; i < n; i++) {
      const att = decoder.GetAttribute(mesh, i);
      const components = att.num_components();
      const byteLength = points * components * 4;
      const ptr = draco._malloc(byteLength);
      try {
        decoder.GetAttributeDataArrayForAllPoints(mesh, att, draco.DT_FLOAT32, byteLength, ptr);
        const values = new Float32Array(draco.HEAPF32.buffer, ptr, points * components).slice();
        attributes.push({ type: att.attribute_type(), components, values });
      } finally {
        draco._free(ptr);
      }
    }
    return { points, faces, indices, attributes };
  } finally {
    draco.destroy(mesh);
    draco.destroy(decoder);
  }
}

self.onmessage = async (event) => {
  const { id, draco: folder, bytes } = event.data;
  try {
    const draco = await loadModule(folder);
    const out = decode(draco, new Int8Array(bytes));
    const transfer = [out.indices.buffer, ...out.attributes.map((a) => a.values.buffer)];
    self.postMessage({ id, ...out }, transfer);
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message ? e.message : e) });
  }
};
