// Bounds-checked little-endian reading and writing of the format's plain fields.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace veneer::proto {

class ByteWriter {
 public:
  std::vector<uint8_t> bytes;
  void u8(uint32_t v) { bytes.push_back(uint8_t(v)); }
  void u16(uint32_t v) {
    u8(v & 0xff);
    u8((v >> 8) & 0xff);
  }
  void u32(uint32_t v) {
    for (int i = 0; i < 4; ++i) u8((v >> (8 * i)) & 0xff);
  }
  void f32(float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    u32(v);
  }
  void varint(uint64_t v) {
    while (v >= 0x80) {
      u8(uint32_t(v & 0x7f) | 0x80);
      v >>= 7;
    }
    u8(uint32_t(v));
  }
  void raw(const uint8_t* p, size_t n) { bytes.insert(bytes.end(), p, p + n); }
  void put_u32_at(size_t at, uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes[at + size_t(i)] = uint8_t((v >> (8 * i)) & 0xff);
  }
};

// Every read checks the remaining length; after the first failure `ok()` is false and reads
// return zeros, so a caller checks once after a group of reads.
class ByteReader {
 public:
  ByteReader(const uint8_t* p, size_t n) : p_(p), end_(p + n) {}
  bool ok() const { return ok_; }
  size_t remaining() const { return size_t(end_ - p_); }
  const uint8_t* here() const { return p_; }
  uint32_t u8() { return need(1) ? *p_++ : 0; }
  uint32_t u16() {
    if (!need(2)) return 0;
    uint32_t v = uint32_t(p_[0]) | uint32_t(p_[1]) << 8;
    p_ += 2;
    return v;
  }
  uint32_t u32() {
    if (!need(4)) return 0;
    uint32_t v = uint32_t(p_[0]) | uint32_t(p_[1]) << 8 | uint32_t(p_[2]) << 16 | uint32_t(p_[3]) << 24;
    p_ += 4;
    return v;
  }
  float f32() {
    uint32_t v = u32();
    float f;
    std::memcpy(&f, &v, 4);
    return f;
  }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      uint32_t b = u8();
      if (!ok_) return 0;
      v |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    ok_ = false;
    return 0;
  }
  bool skip(size_t n) {
    if (!need(n)) return false;
    p_ += n;
    return true;
  }

 private:
  bool need(size_t n) {
    if (!ok_ || size_t(end_ - p_) < n) {
      ok_ = false;
      return false;
    }
    return true;
  }
  const uint8_t* p_;
  const uint8_t* end_;
  bool ok_ = true;
};

}  // namespace veneer::proto
