// Helpers shared by the agent, world and launch processes.
#pragma once

#include <fmpc/net/dds.hpp>
#include <fmpc/net/runtime.hpp>

#include <dds/dds.h>

#include <memory>

namespace fmpc::net {

//! What every process of the deployment starts with: SIGTERM / SIGINT turned into a guard
//! condition (signals.hpp; installed before the participant, whose threads inherit the blocked
//! mask), the participant, that guard, and a wait set with the guard attached. Setup only: throws
//! std::runtime_error naming the failed DDS call.
class Node {
 public:
  explicit Node(const DdsOptions& options);
  ~Node();  //!< unregisters the guard from the stop handler (the participant takes it along)
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  const Participant& participant() const { return *participant_; }
  //! The wait set every loop of the process blocks on (the stop guard is attached).
  WaitSet& waitset() { return ws_; }
  const WaitSet& waitset() const { return ws_; }

 private:
  std::unique_ptr<Participant> participant_;
  GuardCondition guard_;
  WaitSet ws_;
};

//! Lets a reader's (writer's) entity wake a wait set when its matched count changes, and only
//! then (the status is reset by reading the matched count).
void enable_matched_status(dds_entity_t endpoint, bool writer);
//! options with `enclave` as its enclave when it has a keystore and no enclave yet.
DdsOptions in_enclave(DdsOptions options, const std::string& enclave);
//! User + system CPU time of this process [s].
double process_cpu_seconds();
//! Throws std::invalid_argument for scenario features the DDS runtime does not implement.
void check_supported(const sim::Scenario& scenario);
//! The scenario with options.duration applied.
sim::Scenario with_duration(const sim::Scenario& scenario, const RuntimeOptions& options);

}  // namespace fmpc::net
