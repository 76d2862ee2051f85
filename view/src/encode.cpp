#include "encode.hpp"

#include <stdexcept>

namespace fmpc::view::detail {

std::uint64_t get_varint(std::span<const std::uint8_t> in, std::size_t& pos) {
  std::uint64_t u = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (pos >= in.size()) throw std::out_of_range("varint past the end");
    const std::uint8_t b = in[pos++];
    u |= static_cast<std::uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) return u;
  }
  throw std::out_of_range("varint longer than 64 bits");
}

void put_delta2(std::vector<std::uint8_t>& out, std::span<const std::int64_t> series) {
  std::int64_t a = 0, b = 0;  // x_{k-1}, x_{k-2}
  for (std::size_t k = 0; k < series.size(); ++k) {
    const std::int64_t predicted = k == 0 ? 0 : k == 1 ? a : 2 * a - b;
    put_varint(out, zigzag(series[k] - predicted));
    b = a;
    a = series[k];
  }
}

std::vector<std::int64_t> get_delta2(std::span<const std::uint8_t> in, std::size_t& pos, std::size_t count) {
  std::vector<std::int64_t> x(count);
  std::int64_t a = 0, b = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const std::int64_t predicted = k == 0 ? 0 : k == 1 ? a : 2 * a - b;
    x[k] = predicted + unzigzag(get_varint(in, pos));
    b = a;
    a = x[k];
  }
  return x;
}

std::string base64(std::span<const std::uint8_t> bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 3 <= bytes.size(); i += 3) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (const std::size_t rest = bytes.size() - i; rest > 0) {
    std::uint32_t v = std::uint32_t{bytes[i]} << 16;
    if (rest == 2) v |= std::uint32_t{bytes[i + 1]} << 8;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

}  // namespace fmpc::view::detail
