// Reading glTF JSON kept verbatim in an Asset (materials, textures, ...) without throwing: every
// value may be missing or of any type, since it comes from an upload.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace veneer::core {

// j[key] when j is an object that has it, else nullptr (also for j == nullptr).
inline const nlohmann::json* member(const nlohmann::json* j, const char* key) {
  if (j == nullptr || !j->is_object()) return nullptr;
  auto it = j->find(key);
  return it == j->end() ? nullptr : &*it;
}

// j as a finite number, else fallback.
inline double number_or(const nlohmann::json* j, double fallback) {
  if (j == nullptr || !j->is_number()) return fallback;
  double v = j->get<double>();
  return std::isfinite(v) ? v : fallback;
}

// j as an index in [0, 2^31], else -1 (missing, negative, too large or not an integer).
inline int64_t index_or_none(const nlohmann::json* j) {
  if (j == nullptr) return -1;
  if (j->is_number_unsigned()) {
    uint64_t v = j->get<uint64_t>();
    return v > uint64_t(1) << 31 ? -1 : int64_t(v);
  }
  if (j->is_number_integer()) {
    int64_t v = j->get<int64_t>();
    return v < 0 || v > int64_t(1) << 31 ? -1 : v;
  }
  return -1;
}

// A glTF material's alphaMode: "BLEND", "MASK", or "OPAQUE" (also when it is missing, not a
// string or none of the three).
inline const char* alpha_mode_name(const nlohmann::json* material) {
  const nlohmann::json* mode = member(material, "alphaMode");
  if (mode == nullptr || !mode->is_string()) return "OPAQUE";
  const std::string& m = mode->get_ref<const std::string&>();
  return m == "BLEND" ? "BLEND" : m == "MASK" ? "MASK" : "OPAQUE";
}

}  // namespace veneer::core
