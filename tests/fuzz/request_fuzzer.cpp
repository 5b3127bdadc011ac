// libFuzzer target: what our routes parse from a request line: the path segments (model ids,
// texture names, batch numbers) and the query (build options, through httplib's own query
// parser). Nothing that passes validation may name a path outside the store.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include <httplib.h>

#include "server/build.h"
#include "server/store.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string line(reinterpret_cast<const char*>(data), size);
  std::string path = line, query;
  size_t q = line.find('?');
  if (q != std::string::npos) path = line.substr(0, q), query = line.substr(q + 1);
  path = httplib::detail::decode_url(path, false);
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    std::string seg = path.substr(start, end - start);
    if (veneer::server::valid_id(seg) && seg.size() != 32) __builtin_trap();
    if (veneer::server::valid_file_name(seg) && (seg == ".." || seg == "." || seg.find('/') != std::string::npos)) __builtin_trap();
    start = end + 1;
  }
  if (veneer::server::valid_relative_path(path)) {  // no component may climb or be absolute
    if (path.empty() || path[0] == '/') __builtin_trap();
    size_t b = 0;
    while (b <= path.size()) {
      size_t e = path.find('/', b);
      if (e == std::string::npos) e = path.size();
      const std::string part = path.substr(b, e - b);
      if (part.empty() || part == "." || part == "..") __builtin_trap();
      b = e + 1;
    }
  }
  httplib::Params params;
  httplib::detail::parse_query_text(query, params);
  auto o = veneer::server::build_options_from_query(params);
  if (o.is_ok()) {
    auto again = veneer::server::parse_build_options(o->canonical());
    if (!again.is_ok() || again->canonical() != o->canonical()) __builtin_trap();  // canonical form round-trips
  }
  return 0;
}
