// The entropy coder of the batch format: an adaptive binary range coder (the LZMA design:
// 11-bit probabilities, adaptation shift 5, carry propagation through a cached byte) and the
// integer codes built on it. proto/FORMAT.md ("Range coder") specifies it bit for bit; the
// browser client implements the same in JavaScript.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace veneer::proto {

inline constexpr int kProbBits = 11;
inline constexpr uint32_t kProbInit = 1u << (kProbBits - 1);
inline constexpr int kMoveBits = 5;
inline constexpr uint32_t kTop = 1u << 24;

// The decoder's per-symbol functions are small and called from one large loop, where the
// compiler would otherwise keep them as calls.
#if defined(__GNUC__)
#define VENEER_HOT inline __attribute__((always_inline))
#else
#define VENEER_HOT inline
#endif

inline int bit_length(uint32_t v) {
  int n = 0;
  while (v) {
    ++n;
    v >>= 1;
  }
  return n;
}
inline uint32_t zigzag(int32_t v) { return (uint32_t(v) << 1) ^ uint32_t(v >> 31); }
inline int32_t unzigzag(uint32_t v) { return int32_t(v >> 1) ^ -int32_t(v & 1); }

class RangeEncoder {
 public:
  explicit RangeEncoder(std::vector<uint8_t>& out) : out_(out) {}

  // When set, every coded bit adds its cost in bits to *sink (for the bench's per-field table).
  void set_sink(double* sink) { sink_ = sink; }

  void bit(uint16_t& prob, int b) {
    if (sink_) *sink_ -= std::log2((b ? double((1u << kProbBits) - prob) : double(prob)) / double(1u << kProbBits));
    uint32_t bound = (range_ >> kProbBits) * prob;
    if (!b) {
      range_ = bound;
      prob = uint16_t(prob + (((1u << kProbBits) - prob) >> kMoveBits));
    } else {
      low_ += bound;
      range_ -= bound;
      prob = uint16_t(prob - (prob >> kMoveBits));
    }
    while (range_ < kTop) {
      range_ <<= 8;
      shift_low();
    }
  }
  // `n` (<= 32) raw bits of v, most significant first, probability one half each.
  void direct(uint32_t v, int n) {
    if (sink_) *sink_ += n;
    while (n-- > 0) {
      range_ >>= 1;
      if ((v >> n) & 1) low_ += range_;
      while (range_ < kTop) {
        range_ <<= 8;
        shift_low();
      }
    }
  }
  void finish() {
    for (int i = 0; i < 5; ++i) shift_low();
  }
  // Bytes the stream would have if finished now (for cutting batches by size).
  size_t size_estimate() const { return out_.size() + size_t(cache_size_) + 4; }

 private:
  void shift_low() {
    if (uint32_t(low_) < 0xff000000u || (low_ >> 32) != 0) {
      uint8_t carry = uint8_t(low_ >> 32);
      uint8_t temp = cache_;
      do {
        out_.push_back(uint8_t(temp + carry));
        temp = 0xff;
      } while (--cache_size_ != 0);
      cache_ = uint8_t(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00ffffffu) << 8;
  }

  std::vector<uint8_t>& out_;
  uint64_t low_ = 0;
  uint32_t range_ = 0xffffffffu;
  uint8_t cache_ = 0;
  uint64_t cache_size_ = 1;
  double* sink_ = nullptr;
};

class RangeDecoder {
 public:
  RangeDecoder(const uint8_t* data, size_t size) : p_(data), end_(data + size) {
    for (int i = 0; i < 5; ++i) code_ = (code_ << 8) | next();
  }

  VENEER_HOT int bit(uint16_t& prob) {
    uint32_t bound = (range_ >> kProbBits) * prob;
    int b;
    if (code_ < bound) {
      range_ = bound;
      prob = uint16_t(prob + (((1u << kProbBits) - prob) >> kMoveBits));
      b = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      prob = uint16_t(prob - (prob >> kMoveBits));
      b = 1;
    }
    while (range_ < kTop) {
      range_ <<= 8;
      code_ = (code_ << 8) | next();
    }
    return b;
  }
  VENEER_HOT uint32_t direct(int n) {
    uint32_t v = 0;
    while (n-- > 0) {
      range_ >>= 1;
      const uint32_t one = 0u - uint32_t(code_ >= range_);  // raw bits are coin tosses: no branch on them
      code_ -= range_ & one;
      v = (v << 1) | (one & 1u);
      while (range_ < kTop) {
        range_ <<= 8;
        code_ = (code_ << 8) | next();
      }
    }
    return v;
  }
  // Bytes asked for past the end (the encoder's flush makes a valid stream end exactly).
  size_t overrun() const { return overrun_; }

 private:
  VENEER_HOT uint32_t next() {
    if (p_ < end_) return *p_++;
    ++overrun_;
    return 0;
  }
  const uint8_t* p_;
  const uint8_t* end_;
  uint32_t code_ = 0;
  uint32_t range_ = 0xffffffffu;
  size_t overrun_ = 0;
};

// A bit-tree over 2^N symbols (an adaptive N-bit symbol).
template <int N>
struct BitTree {
  uint16_t p[1 << N];
  BitTree() {
    for (auto& x : p) x = uint16_t(kProbInit);
  }
  void encode(RangeEncoder& e, uint32_t sym) {
    uint32_t m = 1;
    for (int i = N - 1; i >= 0; --i) {
      int b = (sym >> i) & 1;
      e.bit(p[m], b);
      m = (m << 1) | uint32_t(b);
    }
  }
  VENEER_HOT uint32_t decode(RangeDecoder& d) {
    uint32_t m = 1;
    for (int i = 0; i < N; ++i) m = (m << 1) | uint32_t(d.bit(p[m]));
    return m - (1u << N);
  }
};

// An unsigned integer as its bit length (adaptive, 0..32) followed by the bits under the
// leading one: the second-highest bit adaptive per length, the rest raw.
struct UintModel {
  BitTree<6> length;
  uint16_t second[33];
  UintModel() {
    for (auto& x : second) x = uint16_t(kProbInit);
  }
  void encode(RangeEncoder& e, uint32_t v) {
    int n = bit_length(v);
    length.encode(e, uint32_t(n));
    if (n >= 2) {
      e.bit(second[n], int((v >> (n - 2)) & 1));
      e.direct(v, n - 2);
    }
  }
  // Returns false for a length over 32 (corrupt).
  VENEER_HOT bool decode(RangeDecoder& d, uint32_t& v) {
    uint32_t n = length.decode(d);
    if (n > 32) return false;
    if (n == 0) {
      v = 0;
      return true;
    }
    if (n == 1) {
      v = 1;
      return true;
    }
    uint32_t hi = 2u | uint32_t(d.bit(second[n]));
    uint32_t lo = d.direct(int(n) - 2);
    v = (n == 32 ? (hi << 30) : (hi << (n - 2))) | lo;
    return true;
  }
};

struct SintModel {
  UintModel u;
  void encode(RangeEncoder& e, int32_t v) { u.encode(e, zigzag(v)); }
  VENEER_HOT bool decode(RangeDecoder& d, int32_t& v) {
    uint32_t z;
    if (!u.decode(d, z)) return false;
    v = unzigzag(z);
    return true;
  }
};

// A value in [0, n) with bit_length(n - 1) raw bits. The decoder rejects values >= n.
inline void encode_uniform(RangeEncoder& e, uint32_t v, uint32_t n) { e.direct(v, n ? bit_length(n - 1) : 0); }
inline bool decode_uniform(RangeDecoder& d, uint32_t n, uint32_t& v) {
  if (n == 0) return false;
  v = d.direct(bit_length(n - 1));
  return v < n;
}

}  // namespace veneer::proto
