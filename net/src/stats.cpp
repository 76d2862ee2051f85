#include <fmpc/net/stats.hpp>

#include <algorithm>
#include <cmath>

namespace fmpc::net {

void LatencyHistogram::record(double us) {
  if (!std::isfinite(us)) return;
  int bin = 0;  // underflow: below 1 us (or negative: clocks of two hosts)
  if (us >= 1.0) bin = 1 + static_cast<int>(std::floor(std::log10(us) * kPerDecade));
  bin = std::min(bin, kBins - 1);
  ++bins_[bin];
  ++count_;
  max_ = std::max(max_, us);
}

double LatencyHistogram::quantile(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::int64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(count_)));
  std::int64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[b];
    if (seen >= std::max<std::int64_t>(rank, 1)) {
      if (b == 0) return 0.5;
      if (b == kBins - 1) return max_;
      return std::pow(10.0, (b - 1 + 0.5) / kPerDecade);
    }
  }
  return max_;
}

void LatencyHistogram::merge(const LatencyHistogram& o) {
  for (int b = 0; b < kBins; ++b) bins_[b] += o.bins_[b];
  count_ += o.count_;
  max_ = std::max(max_, o.max_);
}

void LatencyHistogram::add_bin(int b, std::int64_t count, double max) {
  if (b < 0 || b >= kBins || count <= 0) return;
  bins_[b] += count;
  count_ += count;
  max_ = std::max(max_, max);
}

}  // namespace fmpc::net
