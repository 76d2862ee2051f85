// Checks every message an agent receives before its controller sees it (issue 6, Sec. 2): sender
// known and a neighbour, sent on that sender's topic, finite numbers, plan_length in range, stamp
// neither in the future (beyond a tolerance) nor older than (or equal to) the last accepted one
// from that sender (or, lockstep, the last one handed to the controller: check(..., floor)). A message that fails is dropped and counted; the validator's state changes
// only when a message is accepted. No allocation after construction, never throws in check().
#pragma once

#include <fmpc/mpc/message.hpp>

#include <array>
#include <cstdint>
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
  kStale,           //!< stamp not newer than the last accepted from that sender
};
inline constexpr int kVerdictCount = 8;
const char* to_string(Verdict);

struct ValidationCounters {
  std::array<std::int64_t, kVerdictCount> by_verdict{};  //!< indexed by Verdict
  std::int64_t accepted() const { return by_verdict[0]; }
  std::int64_t stale() const { return by_verdict[static_cast<int>(Verdict::kStale)]; }
  std::int64_t invalid() const;  //!< every rejection except kStale
};

class MessageValidator {
 public:
  //! neighbours: the ids this agent receives from. future_tolerance [s]: clock skew allowed.
  MessageValidator(int self_id, int agents, std::span<const int> neighbours, double future_tolerance);

  //! topic_id: the agent whose topic the message came on. now [s]: the receiver's clock.
  Verdict check(const AgentMessage& m, int topic_id, double now);
  //! As check(), but stale unless the stamp is newer than `floor` [s] given by the caller, instead
  //! of the last accepted one: lockstep passes NeighbourInbox::stale_floor() (the last message
  //! handed to the controller, or the stamp itself for a duplicate), so that a sample arriving
  //! after a newer one from the same sender (a late reader's history) is not stale.
  Verdict check(const AgentMessage& m, int topic_id, double now, double floor);

  const ValidationCounters& counters() const { return counters_; }
  //! Stamp of the newest accepted message from `id` (-inf before the first).
  double last_stamp(int id) const;

 private:
  int self_;
  double tolerance_;
  std::vector<char> neighbour_;   //!< (agents) 1 if a neighbour
  std::vector<double> last_;      //!< (agents) newest accepted stamp [s]
  ValidationCounters counters_;
};

}  // namespace fmpc::net
