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
    case Verdict::kOutOfBounds: return "out_of_bounds";
    case Verdict::kTooFast: return "too_fast";
    case Verdict::kJump: return "jump";
    case Verdict::kStampWindow: return "stamp_window";
    case Verdict::kQuarantined: return "quarantined";
    case Verdict::kMalformed: return "malformed";
  }
  return "?";
}

std::int64_t ValidationCounters::invalid() const {
  std::int64_t n = 0;
  for (int v = 1; v < kVerdictCount; ++v)
    if (v != static_cast<int>(Verdict::kStale)) n += by_verdict[v];
  return n;
}

void Quarantine::add(std::uint64_t writer, std::int64_t until_ns) {
  if (writer == 0) return;
  ++added_;
  for (int q = 0; q < kCapacity; ++q)
    if (writer_[q] == writer) {
      until_[q] = std::max(until_[q], until_ns);
      return;
    }
  int slot = 0;  // the entry ending first (an empty one ends at 0)
  for (int q = 1; q < kCapacity; ++q)
    if (until_[q] < until_[slot]) slot = q;
  writer_[slot] = writer;
  until_[slot] = until_ns;
}

bool Quarantine::holds(std::uint64_t writer, std::int64_t now_ns) const {
  if (writer == 0) return false;
  for (int q = 0; q < kCapacity; ++q)
    if (writer_[q] == writer) return now_ns < until_[q];
  return false;
}

namespace {
std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::min(s, 1e9) * 1e9); }
}  // namespace

MessageValidator::MessageValidator(int self_id, int agents, std::span<const int> neighbours, double future_tolerance,
                                   const MessageBounds& bounds, double quarantine_s)
    : self_(self_id), tolerance_(future_tolerance), bounds_(bounds), quarantine_ns_(to_ns(quarantine_s)) {
  if (agents <= 0) throw std::invalid_argument("validator: agents " + std::to_string(agents) + " must be positive");
  if (!(future_tolerance >= 0.0))
    throw std::invalid_argument("validator: future tolerance " + std::to_string(future_tolerance) + " must be >= 0");
  if (!(quarantine_s >= 0.0)) throw std::invalid_argument("validator: quarantine " + std::to_string(quarantine_s) + " must be >= 0");
  neighbour_.assign(agents, 0);
  last_.assign(agents, -std::numeric_limits<double>::infinity());
  last_at_.assign(agents, std::numeric_limits<double>::quiet_NaN());
  last_x_.assign(agents, Eigen::Vector3d::Zero());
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
  return check(m, topic_id, now, floor, 0, 0);
}

Verdict MessageValidator::judge(const AgentMessage& m, int topic_id, double now, double floor) const {
  const int n = static_cast<int>(neighbour_.size());
  if (m.id < 0 || m.id >= n) return Verdict::kUnknownSender;
  if (m.id != topic_id) return Verdict::kWrongTopic;
  if (m.id == self_ || !neighbour_[m.id]) return Verdict::kNotNeighbour;
  if (m.plan_length < 0 || m.plan_length > kMaxHorizon) return Verdict::kBadPlanLength;
  if (!std::isfinite(m.stamp) || !std::isfinite(m.plan_stamp) || !m.position.allFinite()) return Verdict::kNonFinite;
  for (int s = 0; s < m.plan_length; ++s)
    if (!m.plan[s].allFinite()) return Verdict::kNonFinite;
  if (m.stamp > now + tolerance_ || m.plan_stamp > now + tolerance_) return Verdict::kFuture;
  if (!(std::abs(m.plan_stamp - m.stamp) <= bounds_.plan_skew)) return Verdict::kStampWindow;
  if (!bounds_.inside(m.position)) return Verdict::kOutOfBounds;
  for (int s = 0; s < m.plan_length; ++s)
    if (!bounds_.velocity_ok(m.plan[s])) return Verdict::kTooFast;
  // Eq. 6 with the velocity limits: no vehicle moves farther than max_speed |dt| (+ noise) from
  // where it last was, whichever of the two stamps is older (lockstep may take an older one
  // after a newer one). Before "stale": a forgery of an already accepted stamp is still named.
  const double at = last_at_[m.id];
  if (std::isfinite(at) && !bounds_.flyable(last_x_[m.id], at, m.position, m.stamp)) return Verdict::kJump;
  if (!(m.stamp > floor) || m.stamp < now - bounds_.max_age) return Verdict::kStale;
  return Verdict::kAccepted;
}

Verdict MessageValidator::check(const AgentMessage& m, int topic_id, double now, double floor, std::uint64_t writer,
                                std::int64_t wall_ns) {
  const Verdict v = quarantine_.holds(writer, wall_ns) ? Verdict::kQuarantined : judge(m, topic_id, now, floor);
  counters_.count(v);
  if (quarantines(v)) quarantine_.add(writer, wall_ns + quarantine_ns_);
  if (v == Verdict::kAccepted) {
    last_[m.id] = std::max(last_[m.id], m.stamp);
    last_at_[m.id] = m.stamp;
    last_x_[m.id] = m.position;
  }
  return v;
}

PoseValidator::PoseValidator(int agents, double dt, double tolerance, const MessageBounds& bounds, double quarantine_s)
    : n_(agents), dt_(dt), tolerance_(tolerance), bounds_(bounds), quarantine_ns_(to_ns(quarantine_s)) {
  if (agents <= 0) throw std::invalid_argument("pose validator: agents " + std::to_string(agents) + " must be positive");
  if (!(dt > 0.0)) throw std::invalid_argument("pose validator: dt " + std::to_string(dt) + " must be positive");
  have_.assign(agents, 0);
  last_.assign(agents, -std::numeric_limits<double>::infinity());
  last_x_.assign(agents, Eigen::Vector3d::Zero());
}

void PoseValidator::reject(Verdict v, std::uint64_t writer, std::int64_t wall_ns) {
  counters_.count(v);
  if (quarantines(v)) quarantine_.add(writer, wall_ns + quarantine_ns_);
}

Verdict PoseValidator::check(const PoseSample& p, int topic_id, double earliest, double latest, std::uint64_t writer,
                             std::int64_t wall_ns) {
  const Verdict v = [&] {
    if (quarantine_.holds(writer, wall_ns)) return Verdict::kQuarantined;
    if (topic_id < 0 || topic_id >= n_) return Verdict::kUnknownSender;
    if (p.id != topic_id) return Verdict::kWrongTopic;
    if (!std::isfinite(p.stamp) || !p.position.allFinite()) return Verdict::kNonFinite;
    if (p.stamp > latest + tolerance_) return Verdict::kFuture;
    // A pose of step k is measured at k T (lockstep and realtime alike).
    if (!(std::abs(p.stamp - static_cast<double>(p.step) * dt_) <= 1e-6 * std::max(1.0, std::abs(p.stamp))))
      return Verdict::kStampWindow;
    if (!bounds_.inside(p.position)) return Verdict::kOutOfBounds;
    if (have_[topic_id] && !bounds_.flyable(last_x_[topic_id], last_[topic_id], p.position, p.stamp)) return Verdict::kJump;
    if ((have_[topic_id] && !(p.stamp > last_[topic_id])) || p.stamp < earliest - tolerance_) return Verdict::kStale;
    return Verdict::kAccepted;
  }();
  counters_.count(v);
  if (quarantines(v)) quarantine_.add(writer, wall_ns + quarantine_ns_);
  if (v == Verdict::kAccepted) {
    have_[topic_id] = 1;
    last_[topic_id] = p.stamp;
    last_x_[topic_id] = p.position;
  }
  return v;
}

}  // namespace fmpc::net
