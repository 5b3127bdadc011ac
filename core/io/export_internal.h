// Shared by the exporters; not part of the public API.
#pragma once

#include <string>
#include <vector>

#include "core/asset.h"
#include "core/status.h"

namespace veneer::core {

// A file name for each image, unique, without directories: the original name when it had one,
// otherwise "image<N>.<ext>".
std::vector<std::string> image_file_names(const Asset& asset);

Status write_bytes(const std::string& path, const void* data, size_t size);

// "dir/name.ext" -> {"dir/", "name"}.
void split_path(const std::string& path, std::string* dir, std::string* stem);

Status export_obj(const Asset& asset, const std::string& path);

}  // namespace veneer::core
