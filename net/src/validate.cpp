#include <fmpc/net/validate.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace fmpc::net {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::kAccepted: return "accepted";
    case Verdict::kUnknownSender: return "unknown_sender";
    case Verdict::kNotNeighbour: return "not_neighbour";
    case Verdict::kWrongTopic: return "wrong_topic";
    case Verdict::kNonFinite: return "non_finite";
    case Verdict::kBadPlanLength: return "bad_plan_length";
    case Verdict::kFuture: return "future_stamp";
    case Verdict::kStale: return "stale";
  }
  return "?";
}

std::int64_t ValidationCounters::invalid() const {
  std::int64_t n = 0;
  for (int v = 1; v < kVerdictCount; ++v)
    if (v != static_cast<int>(Verdict::kStale)) n += by_verdict[v];
  return n;
}

MessageValidator::MessageValidator(int self_id, int agents, std::span<const int> neighbours, double future_tolerance)
    : self_(self_id), tolerance_(future_tolerance) {
  if (agents <= 0) throw std::invalid_argument("validator: agents " + std::to_string(agents) + " must be positive");
  if (!(future_tolerance >= 0.0))
    throw std::invalid_argument("validator: future tolerance " + std::to_string(future_tolerance) + " must be >= 0");
  neighbour_.assign(agents, 0);
  last_.assign(agents, -std::numeric_limits<double>::infinity());
  for (int j : neighbours) {
    if (j < 0 || j >= agents || j == self_id)
      throw std::invalid_argument("validator: neighbour " + std::to_string(j) + " out of range");
    neighbour_[j] = 1;
  }
}

double MessageValidator::last_stamp(int id) const {
  if (id < 0 || id >= static_cast<int>(last_.size())) return -std::numeric_limits<double>::infinity();
  return last_[id];
}

Verdict MessageValidator::check(const AgentMessage& m, int topic_id, double now) {
  const bool known = m.id >= 0 && m.id < static_cast<int>(last_.size());
  return check(m, topic_id, now, known ? last_[m.id] : -std::numeric_limits<double>::infinity());
}

Verdict MessageValidator::check(const AgentMessage& m, int topic_id, double now, double floor) {
  const Verdict v = [&] {
    const int n = static_cast<int>(neighbour_.size());
    if (m.id < 0 || m.id >= n) return Verdict::kUnknownSender;
    if (m.id != topic_id) return Verdict::kWrongTopic;
    if (m.id == self_ || !neighbour_[m.id]) return Verdict::kNotNeighbour;
    if (m.plan_length < 0 || m.plan_length > kMaxHorizon) return Verdict::kBadPlanLength;
    if (!std::isfinite(m.stamp) || !std::isfinite(m.plan_stamp) || !m.position.allFinite()) return Verdict::kNonFinite;
    for (int s = 0; s < m.plan_length; ++s)
      if (!m.plan[s].allFinite()) return Verdict::kNonFinite;
    if (m.stamp > now + tolerance_ || m.plan_stamp > now + tolerance_) return Verdict::kFuture;
    if (!(m.stamp > floor)) return Verdict::kStale;
    return Verdict::kAccepted;
  }();
  ++counters_.by_verdict[static_cast<int>(v)];
  if (v == Verdict::kAccepted) last_[m.id] = std::max(last_[m.id], m.stamp);
  return v;
}

}  // namespace fmpc::net
