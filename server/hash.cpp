#include "server/hash.h"

namespace veneer::server {

namespace {
__extension__ typedef unsigned __int128 u128;

// FNV-128: prime 2^88 + 2^8 + 0x3b, offset basis 0x6c62272e07bb014262b821756295c58d.
constexpr uint64_t kOffsetHi = 0x6c62272e07bb0142ull, kOffsetLo = 0x62b821756295c58dull;
constexpr u128 kPrime = (u128(1) << 88) | (u128(1) << 8) | u128(0x3b);
}  // namespace

Hasher::Hasher() : hi_(kOffsetHi), lo_(kOffsetLo) {}

void Hasher::update(const void* data, size_t size) {
  u128 h = (u128(hi_) << 64) | lo_;
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= kPrime;
  }
  hi_ = uint64_t(h >> 64);
  lo_ = uint64_t(h);
}

std::string Hasher::hex() const {
  static const char* digits = "0123456789abcdef";
  std::string out(32, '0');
  for (int i = 0; i < 16; ++i) {
    out[15 - i] = digits[(hi_ >> (4 * i)) & 15];
    out[31 - i] = digits[(lo_ >> (4 * i)) & 15];
  }
  return out;
}

std::string hash_hex(const void* data, size_t size) {
  Hasher h;
  h.update(data, size);
  return h.hex();
}

}  // namespace veneer::server
