// One neighbour's messages at an agent: those accepted and not yet handed to the controller, in
// stamp order, each with the time from which it is usable (the injected delay, the lockstep rule),
// and the last one handed over. Fixed capacity, no allocation, never throws.
//
// Why stamp order and not arrival order: a reader that a writer discovers late receives the
// writer's kept history after the writer's newer live samples may have arrived (a DDS ordering
// that nothing forbids); in lockstep, the state a step waits for must still reach the controller.
// So in lockstep "stale" means "not newer than the last one handed over (or already waiting)"
// (stale_floor()), the step waits for the state of the previous step itself (arrived()), and
// release() hands the messages over in stamp order (docs/dds.md, "Lockstep is deterministic").
#pragma once

#include <fmpc/mpc/message.hpp>

#include <array>
#include <cmath>
#include <limits>

namespace fmpc::net {

class NeighbourInbox {
 public:
  static constexpr int kCapacity = 64;
  static constexpr double kEps = 1e-9;  //!< [s] stamps within this are the same step

  //! What the validator judges "stale" against for a message stamped `stamp`: the stamp of the
  //! last message handed to the controller (-inf before the first), or `stamp` itself if a
  //! message with that stamp is already waiting (a duplicate).
  double stale_floor(double stamp) const {
    for (int q = 0; q < count_; ++q)
      if (std::abs(at(q).stamp - stamp) <= kEps) return stamp;
    return have_ ? latest_.stamp : -std::numeric_limits<double>::infinity();
  }

  //! Inserts m in stamp order, usable from `release` [s]. Full: the oldest waiting message goes
  //! first (returns true then).
  bool insert(const AgentMessage& m, double release) {
    const bool overflow = count_ == kCapacity;
    if (overflow) {
      head_ = (head_ + 1) % kCapacity;
      --count_;
    }
    int q = count_;  // from the tail: in order (the usual case) it stays there
    while (q > 0 && at(q - 1).stamp > m.stamp) {
      at(q) = at(q - 1);
      release_at(q) = release_at(q - 1);
      --q;
    }
    at(q) = m;
    release_at(q) = release;
    ++count_;
    return overflow;
  }

  //! Hands over, in stamp order, every waiting message usable by time t (the newest becomes
  //! latest()); stops at the first that is not usable yet.
  void release(double t) {
    while (count_ > 0 && release_at(0) <= t + kEps) {
      latest_ = at(0);
      have_ = true;
      head_ = (head_ + 1) % kCapacity;
      --count_;
    }
  }

  //! Whether the message stamped `stamp` has arrived: it is waiting, or the last one handed over
  //! is that one or newer.
  bool arrived(double stamp) const {
    if (have_ && latest_.stamp >= stamp - kEps) return true;
    for (int q = 0; q < count_; ++q)
      if (std::abs(at(q).stamp - stamp) <= kEps) return true;
    return false;
  }

  bool have() const { return have_; }                  //!< a message was handed over
  const AgentMessage& latest() const { return latest_; }  //!< the last one handed over
  int waiting() const { return count_; }
  //! Stamp of the q-th waiting message in stamp order (0: the oldest).
  double waiting_stamp(int q) const { return at(q).stamp; }

 private:
  AgentMessage& at(int q) { return queue_[(head_ + q) % kCapacity]; }
  const AgentMessage& at(int q) const { return queue_[(head_ + q) % kCapacity]; }
  double& release_at(int q) { return release_[(head_ + q) % kCapacity]; }
  double release_at(int q) const { return release_[(head_ + q) % kCapacity]; }

  std::array<AgentMessage, kCapacity> queue_{};
  std::array<double, kCapacity> release_{};  //!< [s] from when queue_[.] is usable
  int head_ = 0, count_ = 0;
  AgentMessage latest_;
  bool have_ = false;
};

}  // namespace fmpc::net
