#include "core/io/image_info.h"

#include <climits>
#include <cstring>

#include <stb_image.h>

namespace veneer::core {

std::string sniff_image_mime(const std::vector<uint8_t>& b, const std::string& declared) {
  if (b.size() >= 8 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G') return "image/png";
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return "image/jpeg";
  if (b.size() >= 12 && std::memcmp(b.data(), "RIFF", 4) == 0 && std::memcmp(b.data() + 8, "WEBP", 4) == 0)
    return "image/webp";
  return declared;
}

bool image_dimensions(const std::vector<uint8_t>& bytes, int* width, int* height, int* channels) {
  if (bytes.empty() || bytes.size() > size_t(INT_MAX)) return false;
  return stbi_info_from_memory(bytes.data(), int(bytes.size()), width, height, channels) != 0;
}

}  // namespace veneer::core
