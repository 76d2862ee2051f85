// Message statistics of one process: counts and a latency histogram (fixed log-spaced bins, no
// allocation when recording), written as JSON for messages.json (docs/dds.md).
#pragma once

#include <array>
#include <cstdint>

namespace fmpc::net {

//! Latencies from 1 us to 100 s in log-spaced bins (40 per decade, relative resolution 6 %).
class LatencyHistogram {
 public:
  static constexpr int kPerDecade = 40;
  static constexpr int kDecades = 8;
  static constexpr int kBins = kPerDecade * kDecades + 2;  //!< + underflow and overflow

  void record(double us);
  std::int64_t count() const { return count_; }
  //! The q-quantile (0 <= q <= 1) [us], bin centre (geometric); 0 if empty.
  double quantile(double q) const;
  double max() const { return max_; }
  void merge(const LatencyHistogram& o);
  //! Raw access for serialisation: bin b's count; add_bin() adds to it (and to the total).
  std::int64_t bin(int b) const { return bins_[b]; }
  void add_bin(int b, std::int64_t count, double max);

 private:
  std::array<std::int64_t, kBins> bins_{};
  std::int64_t count_ = 0;
  double max_ = 0.0;
};

}  // namespace fmpc::net
