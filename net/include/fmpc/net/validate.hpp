// Checks every message a process receives before it is used (issue 6, Sec. 2; issue 17): no
// message can steer a quadcopter outside what is physically possible.
//
// A neighbour's state (MessageValidator): sender known and a neighbour, sent on that sender's
// topic, finite numbers, plan_length in range; position inside the scenario's envelope and no
// farther from the sender's last accepted position than it can fly in the time between; plan
// entries within the velocity limits; stamp neither in the future of the receiver's clock
// (beyond a tolerance) nor older than (or equal to) the last accepted one from that sender (or,
// lockstep, the last one handed to the controller: check(..., floor)), nor older than the
// receiver's window; plan stamp close to the stamp. A pose (PoseValidator) likewise: its topic's
// id, finite, inside the envelope, a jump no larger than flyable, its stamp within the receiver's
// window and consistent with its step.
//
// A writer (a DDS publication handle) that sends an implausible sample is quarantined: its
// samples are ignored (counted as `quarantined`) for `quarantine_s` of wall clock; the others'
// are not, so the genuine next sample of a topic is not lost behind a forged one, whatever its
// stamp. A stale sample does not quarantine (a late reader's history is stale, not hostile). The
// validators' state changes only when a sample is accepted. No allocation after construction;
// check() never throws.
#pragma once

#include <fmpc/mpc/message.hpp>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace fmpc::net {

enum class Verdict : std::uint8_t {
  kAccepted,
  kUnknownSender,   //!< id outside [0, number of agents)
  kNotNeighbour,    //!< a known agent this one does not receive from (or itself)
  kWrongTopic,      //!< the id does not match the topic it came on
  kNonFinite,       //!< NaN or infinity in a stamp, the position or a used plan entry
  kBadPlanLength,   //!< plan_length outside [0, kMaxHorizon]
  kFuture,          //!< stamp or plan_stamp later than now + tolerance
  kStale,           //!< stamp not newer than the last accepted from that sender, or too old
  kOutOfBounds,     //!< position outside the scenario's envelope
  kTooFast,         //!< a velocity (command, plan entry) outside the velocity limits
  kJump,            //!< farther from the last accepted position than flyable in the time between
  kStampWindow,     //!< stamp inconsistent: plan stamp far from the stamp, step or clock mismatch
  kQuarantined,     //!< from a writer ignored for a while after an implausible sample
  kMalformed,       //!< a mission command that no scenario could obey (mission_command.hpp)
};
inline constexpr int kVerdictCount = 14;
const char* to_string(Verdict);

//! Whether a verdict puts the writer into quarantine (every rejection except stale).
constexpr bool quarantines(Verdict v) { return v != Verdict::kAccepted && v != Verdict::kStale && v != Verdict::kQuarantined; }

//! What is physically possible in a scenario (runtime_common.hpp: bounds_of()). The default
//! bounds nothing (every finite value passes).
struct MessageBounds {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());  //!< [m] envelope
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());   //!< [m]
  Eigen::Vector3d v_min = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());  //!< [m/s] per axis
  Eigen::Vector3d v_max = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());   //!< [m/s]
  double max_speed = std::numeric_limits<double>::infinity();  //!< [m/s] of a vehicle (norm), for jumps
  double jump_margin = 0.0;   //!< [m] measurement noise and rounding allowed on top of a jump
  double max_age = std::numeric_limits<double>::infinity();  //!< [s] older than now - this: stale
  double plan_skew = std::numeric_limits<double>::infinity();  //!< [s] |plan_stamp - stamp| allowed

  bool inside(const Eigen::Vector3d& p) const {
    return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
  }
  bool velocity_ok(const Eigen::Vector3d& u) const {
    return (u.array() >= v_min.array()).all() && (u.array() <= v_max.array()).all();
  }
  //! A move from `a` at time ta to `b` at time tb [s] is flyable.
  bool flyable(const Eigen::Vector3d& a, double ta, const Eigen::Vector3d& b, double tb) const {
    if (!(max_speed < std::numeric_limits<double>::infinity())) return true;  // unbounded (inf * 0 is NaN)
    const double dt = ta > tb ? ta - tb : tb - ta;
    return (b - a).norm() <= max_speed * dt + jump_margin;
  }
};

//! Writers ignored until a wall-clock time. Fixed capacity: when full, the entry ending first is
//! replaced. Handle 0 means "unknown writer" and is never quarantined.
class Quarantine {
 public:
  static constexpr int kCapacity = 32;
  void add(std::uint64_t writer, std::int64_t until_ns);
  //! Whether `writer` is still ignored at wall time now_ns [ns].
  bool holds(std::uint64_t writer, std::int64_t now_ns) const;
  std::int64_t added() const { return added_; }  //!< number of times a writer was quarantined

 private:
  std::array<std::uint64_t, kCapacity> writer_{};
  std::array<std::int64_t, kCapacity> until_{};
  std::int64_t added_ = 0;
};

struct ValidationCounters {
  std::array<std::int64_t, kVerdictCount> by_verdict{};  //!< indexed by Verdict
  std::int64_t accepted() const { return by_verdict[0]; }
  std::int64_t stale() const { return by_verdict[static_cast<int>(Verdict::kStale)]; }
  std::int64_t invalid() const;  //!< every rejection except kStale
  void count(Verdict v) { ++by_verdict[static_cast<int>(v)]; }
};

class MessageValidator {
 public:
  //! neighbours: the ids this agent receives from. future_tolerance [s]: clock skew allowed.
  //! bounds: what is physically possible; quarantine_s [s wall]: how long a writer is ignored.
  MessageValidator(int self_id, int agents, std::span<const int> neighbours, double future_tolerance,
                   const MessageBounds& bounds = {}, double quarantine_s = 0.0);

  //! topic_id: the agent whose topic the message came on. now [s]: the receiver's clock.
  Verdict check(const AgentMessage& m, int topic_id, double now);
  //! As check(), but stale unless the stamp is newer than `floor` [s] given by the caller, instead
  //! of the last accepted one: lockstep passes NeighbourInbox::stale_floor() (the last message
  //! handed to the controller, or the stamp itself for a duplicate), so that a sample arriving
  //! after a newer one from the same sender (a late reader's history) is not stale.
  Verdict check(const AgentMessage& m, int topic_id, double now, double floor);
  //! As check(m, topic_id, now, floor), from DDS writer `writer` (publication handle; 0 unknown)
  //! at wall time wall_ns [ns]: a writer in quarantine is ignored, one that sends an implausible
  //! sample is put there.
  Verdict check(const AgentMessage& m, int topic_id, double now, double floor, std::uint64_t writer, std::int64_t wall_ns);

  const ValidationCounters& counters() const { return counters_; }
  const Quarantine& quarantine() const { return quarantine_; }
  //! Stamp of the newest accepted message from `id` (-inf before the first).
  double last_stamp(int id) const;

 private:
  Verdict judge(const AgentMessage& m, int topic_id, double now, double floor) const;
  int self_;
  double tolerance_;
  MessageBounds bounds_;
  std::int64_t quarantine_ns_;
  std::vector<char> neighbour_;         //!< (agents) 1 if a neighbour
  std::vector<double> last_;            //!< (agents) newest accepted stamp [s]
  std::vector<double> last_at_;         //!< (agents) stamp of the last accepted position [s]
  std::vector<Eigen::Vector3d> last_x_; //!< (agents) the last accepted position [m]
  ValidationCounters counters_;
  Quarantine quarantine_;
};

//! A received pose, the fields that are judged.
struct PoseSample {
  int id = -1;
  std::int64_t step = -1;
  double stamp = 0.0;                            //!< [s]
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  //!< [m]
};

//! Judges the poses of n quadcopters (one topic each) at one receiver.
class PoseValidator {
 public:
  //! dt [s]: the control period (a pose of step k is stamped k dt); tolerance [s]: clock skew.
  PoseValidator(int agents, double dt, double tolerance, const MessageBounds& bounds = {}, double quarantine_s = 0.0);
  //! topic_id: whose pose topic. [earliest, latest] [s]: the receiver's window for stamps
  //! (tolerance added to latest); a stamp not newer than the last accepted of that topic is stale.
  Verdict check(const PoseSample& p, int topic_id, double earliest, double latest, std::uint64_t writer, std::int64_t wall_ns);
  //! Counts (and quarantines for) a verdict the caller reached itself (the realtime clock check).
  void reject(Verdict v, std::uint64_t writer, std::int64_t wall_ns);
  const ValidationCounters& counters() const { return counters_; }
  const Quarantine& quarantine() const { return quarantine_; }

 private:
  int n_;
  double dt_, tolerance_;
  MessageBounds bounds_;
  std::int64_t quarantine_ns_;
  std::vector<char> have_;
  std::vector<double> last_;            //!< (n) stamp of the last accepted pose [s]
  std::vector<Eigen::Vector3d> last_x_; //!< (n) its position [m]
  ValidationCounters counters_;
  Quarantine quarantine_;
};

}  // namespace fmpc::net
