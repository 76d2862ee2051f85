// The replay's compact encodings (decoded by viewer/src/decode.js; both sides must agree):
//   varint   unsigned LEB128: 7 bits a byte, least significant group first, high bit = more;
//   zigzag   signed -> unsigned: 0, -1, 1, -2, ... -> 0, 1, 2, 3, ...;
//   delta2   a series x_0, x_1, ... as the residuals x_k - p_k of the linear prediction
//            p_0 = 0, p_1 = x_0, p_k = 2 x_{k-1} - x_{k-2} (smooth paths give small residuals);
//   base64   RFC 4648 with padding.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace fmpc::view::detail {

inline std::uint64_t zigzag(std::int64_t v) {
  return (static_cast<std::uint64_t>(v) << 1) ^ static_cast<std::uint64_t>(v >> 63);
}
inline std::int64_t unzigzag(std::uint64_t u) {
  return static_cast<std::int64_t>(u >> 1) ^ -static_cast<std::int64_t>(u & 1);
}

inline void put_varint(std::vector<std::uint8_t>& out, std::uint64_t u) {
  while (u >= 0x80) {
    out.push_back(static_cast<std::uint8_t>(u | 0x80));
    u >>= 7;
  }
  out.push_back(static_cast<std::uint8_t>(u));
}

//! Reads one varint at `pos` (advanced); throws std::out_of_range past the end.
std::uint64_t get_varint(std::span<const std::uint8_t> in, std::size_t& pos);

//! Appends the delta2 residuals of `series` (zigzag varints).
void put_delta2(std::vector<std::uint8_t>& out, std::span<const std::int64_t> series);
//! Inverse of put_delta2: `count` values from `pos` (advanced).
std::vector<std::int64_t> get_delta2(std::span<const std::uint8_t> in, std::size_t& pos, std::size_t count);

std::string base64(std::span<const std::uint8_t> bytes);

}  // namespace fmpc::view::detail
