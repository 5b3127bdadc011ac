// JSON text that cannot throw on its strings.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace veneer::core {

// `j` as JSON text (indent as nlohmann's dump(): -1 for one line), with every byte sequence that
// is not UTF-8 replaced by U+FFFD. Names from OBJ files, upload names and importer messages that
// quote a file's bytes need not be UTF-8, and nlohmann's plain dump() throws on them.
inline std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace veneer::core
