// What an encoded image is, without decoding it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace veneer::core {

// "image/png", "image/jpeg" or "image/webp" from the magic bytes; `declared` otherwise.
std::string sniff_image_mime(const std::vector<uint8_t>& bytes, const std::string& declared = "");

// Width, height and channel count from the header; false when the format is not readable.
bool image_dimensions(const std::vector<uint8_t>& bytes, int* width, int* height, int* channels);

}  // namespace veneer::core
