// Content hashes for the store: model ids and strong ETags.
//
// FNV-1a with a 128-bit state (the published FNV-128 prime and offset basis), written here so
// the store needs no crypto dependency. It is not a cryptographic hash: ids are addresses, not
// proofs, and an attacker who can upload can only ever create models of their own. Output is
// 32 lower-case hex characters, the form ids are validated against (server/store.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace veneer::server {

class Hasher {
 public:
  Hasher();
  void update(const void* data, size_t size);
  void update(const std::string& s) { update(s.data(), s.size()); }
  // 32 lower-case hex characters of the state so far.
  std::string hex() const;

 private:
  uint64_t hi_, lo_;
};

// hex of FNV-1a-128 over `size` bytes.
std::string hash_hex(const void* data, size_t size);

}  // namespace veneer::server
