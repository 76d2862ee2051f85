// Generated swarm scenarios for scaling benchmarks (issue 4, section 3): random starts in a square
// sized for a constant density, a random target formation near the starts, a symmetric k-nearest
// graph (joined into one component), random columns, a finite sensing radius.
#pragma once

#include <fmpc/sim/scenario.hpp>

#include <cstdint>

namespace fmpc::sim {

//! kLocal: the generated swarm below (targets near the starts); kSwap: an antipodal circle swap
//! (make_swap: complete graph, everyone through the centre), the dense workload of issue 13.
enum class SwarmWorkload { kLocal, kSwap };
const char* to_string(SwarmWorkload);

struct SwarmSpec {
  SwarmWorkload workload = SwarmWorkload::kLocal;
  int agents = 100;
  std::uint64_t seed = 1;
  double spacing = 2.0;          //!< [m] mean spacing: the square has side spacing * sqrt(agents)
  double min_start_distance = 0.8;  //!< [m] starts (and targets) at least this far apart (> D)
  double target_offset = 2.0;    //!< [m] each target is within this of its start (per axis, x-y)
  int k_nearest = 4;             //!< graph: each quadcopter linked to its k nearest (symmetrised)
  double columns_per_agent = 0.1;  //!< random vertical columns, radius 0.15 m
  double sensing_radius = 3.0;   //!< [m]
};

//! A valid scenario (validate_scenario passes) with the robust defaults, connectivity on with
//! E = 1.5 x the longest initial edge, noise 0.01 m; for kSwap, make_swap of a circle (only
//! `agents` and `seed` are used).
Scenario make_swarm(const SwarmSpec& spec);

struct SwarmBenchResult {
  SwarmWorkload workload = SwarmWorkload::kLocal;
  int agents = 0;
  int steps = 0;                 //!< measured swarm steps (after the warm-up)
  int threads = 1;
  double step_ms_median = 0.0;   //!< wall time of one swarm step (all quadcopters, both phases) [ms]
  double step_ms_p99 = 0.0;
  double realtime_factor = 0.0;  //!< T / median step time
  double agent_us = 0.0;         //!< median step time / agents [us]
  //! Median over steps of the process CPU time of a step (every thread) / agents [us]: what a
  //! quadcopter-step costs whatever the load, and with agent_us x threads the threading efficiency.
  double cpu_us_per_agent = 0.0;
  double solve_us_median = 0.0;  //!< controller build + solve time per quadcopter-step [us]
  double rss_mb = 0.0;           //!< resident memory after the run [MiB]
  double load_average = 0.0;     //!< 1-minute load average after the run (/proc/loadavg): judge wall times by it
  int relaxed = 0, fallback = 0; //!< quadcopter-steps with those statuses
};

//! Flies make_swarm(spec) for warmup + steps swarm steps on `threads` threads, timing each step;
//! steps = 0: until the scenario ends (a swap: until it is settled, its dense phase included).
SwarmBenchResult bench_swarm(const SwarmSpec& spec, int steps, int warmup, int threads);
//! {"swarm": [{"agents": N, "step_ms_median": .., "step_ms_p99": .., "realtime_factor": .., "rss_mb": .., ...}]}
std::string swarm_bench_json(const std::vector<SwarmBenchResult>& results);

}  // namespace fmpc::sim
