// What a Draco block claims, read before the Draco decoder sees it.
//
// Draco sizes its buffers by the counts at the start of a block before it reads what they
// count, so a few bytes of an untrusted block can ask for gigabytes. Readers of untrusted Draco
// bytes (uploads with KHR_draco_mesh_compression, the base mesh of proto/FORMAT.md) read the
// header and the connectivity counts here and bound them first.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/status.h"

namespace veneer::core {

struct DracoHeader {
  int major = 0, minor = 0;  // bitstream version
  int type = 0;              // 0 point cloud, 1 triangle mesh
  int method = 0;            // 0 sequential, 1 edgebreaker
  int flags = 0;             // 0x8000: metadata follows the header
  uint32_t faces = 0;        // the mesh's face count
  uint32_t points = 0;       // sequential: the point count; edgebreaker: the encoded vertices
};

// Reads the header of a Draco bitstream 2.2 triangle mesh (the version KHR_draco_mesh_compression
// is written against) and its face and point counts: for the sequential method the two LEB128
// varints after the header, for edgebreaker the traversal type byte, then the encoded vertex
// and face counts. Errors: kUnsupportedFormat for another bitstream version, a point cloud, a
// method other than these two or metadata (which comes before the counts); kCorrupt for no
// Draco magic or truncated counts.
Result<DracoHeader> read_draco_header(const uint8_t* data, size_t size);

// Draco's face and point counts within what `size` bytes can hold (at most 1024 + 64 per byte
// each: Draco's entropy-coded connectivity takes a bit or more per face, and every point has
// attribute data) and within `max_bytes` at 64 bytes each; kCorrupt or kTooLarge otherwise.
Status check_draco_counts(const DracoHeader& h, size_t size, uint64_t max_bytes);

}  // namespace veneer::core
