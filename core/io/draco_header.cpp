#include "core/io/draco_header.h"

#include <cstring>
#include <string>

namespace veneer::core {

Result<DracoHeader> read_draco_header(const uint8_t* d, size_t n) {
  if (n < 11 || std::memcmp(d, "DRACO", 5) != 0) return corrupt("not a Draco block (no DRACO header)");
  DracoHeader h;
  h.major = d[5];
  h.minor = d[6];
  h.type = d[7];
  h.method = d[8];
  h.flags = d[9] | (d[10] << 8);
  if (h.major != 2 || h.minor != 2)
    return unsupported("Draco bitstream " + std::to_string(h.major) + "." + std::to_string(h.minor) +
                       " (KHR_draco_mesh_compression is bitstream 2.2)");
  if (h.type != 1) return unsupported("a Draco block that is not a triangle mesh (type " + std::to_string(h.type) + ")");
  if (h.method != 0 && h.method != 1) return unsupported("Draco method " + std::to_string(h.method));
  if (h.flags & 0x8000) return unsupported("Draco metadata");
  size_t p = 11;
  auto varint = [&](uint32_t* v) {
    uint64_t x = 0;
    for (int shift = 0; shift <= 28; shift += 7) {
      if (p >= n) return false;
      const uint8_t b = d[p++];
      x |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        if (x > 0xffffffffu) return false;
        *v = uint32_t(x);
        return true;
      }
    }
    return false;
  };
  bool ok;
  if (h.method == 0) {
    ok = varint(&h.faces) && varint(&h.points);
  } else {
    ok = p++ < n && varint(&h.points) && varint(&h.faces);  // the traversal type, then vertices, faces
  }
  if (!ok) return corrupt("a Draco block whose face and point counts are truncated or too large");
  return h;
}

Status check_draco_counts(const DracoHeader& h, size_t size, uint64_t max_bytes) {
  const double room = 1024.0 + 64.0 * double(size);
  if (double(h.faces) > room || double(h.points) > room)
    return corrupt("a Draco block of " + std::to_string(size) + " bytes claims " + std::to_string(h.faces) + " faces and " +
                   std::to_string(h.points) + " points");
  if ((double(h.faces) + double(h.points)) * 64 > double(max_bytes))
    return too_large("a Draco mesh of " + std::to_string(h.faces) + " faces is over the import's memory limit");
  return Status::ok();
}

}  // namespace veneer::core
