// libFuzzer target: the manifest reader (JSON parse, validate_manifest, asset_shell) on arbitrary
// bytes. Seeds: manifests of the golden grid and the demo models.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "proto/proto.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  if (!veneer::proto::validate_manifest(j).is_ok()) return 0;
  auto shell = veneer::proto::asset_shell(j);
  if (!shell.is_ok()) __builtin_trap();  // a valid manifest must give its materials
  for (const auto& im : shell->images)
    if (im.uri.find("..") != std::string::npos || im.uri.empty() || im.uri[0] == '/') __builtin_trap();
  return 0;
}
