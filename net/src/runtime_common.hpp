// Helpers shared by the agent, world and launch processes.
#pragma once

#include <fmpc/net/runtime.hpp>

#include <dds/dds.h>

namespace fmpc::net {

//! Lets a reader's (writer's) entity wake a wait set when its matched count changes, and only
//! then (the status is reset by reading the matched count).
void enable_matched_status(dds_entity_t endpoint, bool writer);
//! User + system CPU time of this process [s].
double process_cpu_seconds();
//! Throws std::invalid_argument for scenario features the DDS runtime does not implement.
void check_supported(const sim::Scenario& scenario);
//! The scenario with options.duration applied.
sim::Scenario with_duration(const sim::Scenario& scenario, const RuntimeOptions& options);

}  // namespace fmpc::net
