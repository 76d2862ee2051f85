// Antipodal swaps (issue 13): the field's standard stress test for dense swarms. N quadcopters
// start on a circle (x-y, collision plane xy) or on a sphere (collision plane xyz) and each flies
// to the diametrically opposite point, everyone crossing the centre at once. The formation is
// the reflected start configuration (d_i = -p_i), reached by consensus over the complete graph;
// D = 0.5 m, velocity limit 2 m/s, noise 0.01 m, connectivity off, the robust defaults otherwise.
#pragma once

#include <fmpc/sim/scenario.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace fmpc::sim {

enum class SwapShape { kCircle, kSphere };
const char* to_string(SwapShape);

struct SwapSpec {
  int agents = 8;
  SwapShape shape = SwapShape::kCircle;
  Architecture architecture = Architecture::kDistributed;
  double drop = 0.0;                 //!< network.drop of the run
  double delay = 0.0;                //!< [s] network.delay of the run
  std::uint64_t seed = 1;            //!< the run's seed: start perturbations, noise, losses
  double safety_distance = 0.5;      //!< D [m]
  double velocity_limit = 2.0;       //!< [m/s] per axis
  double noise = 0.01;               //!< [m] position noise
  double perturbation = 0.1;         //!< [m] each start moves by up to this (uniform in a disc / ball)
  //! [m] smallest radius; the radius is the larger of this and the smallest one at which
  //! neighbouring unperturbed starts are 2 (D + perturbation) apart, so that perturbed starts stay
  //! 2 D apart (swap_radius). 4 m is the radius of the issue's own 8-quadcopter example.
  double min_radius = 4.0;
  //! The consensus graph: complete up to this many quadcopters (the experiment); beyond,
  //! the circulant graph joining i to i +- 2^m mod N (m = 0, 1, ..., 2^m < N/2): about 2 log2 N
  //! neighbours, with a spectral gap large enough that consensus still takes a few steps, where
  //! a complete graph of 1000 would send a million messages per step. Both graphs are regular, so
  //! the consensus point is the same (the centre), and so is the formation.
  int complete_up_to = 256;
};

//! The circulant "powers of two" graph of SwapSpec::complete_up_to.
Eigen::MatrixXi power_of_two_graph(int n);
//! "complete" or "powers-of-two": the graph make_swap uses for `spec`.
const char* swap_graph_name(const SwapSpec& spec);

//! The radius of the start circle or sphere [m] (see SwapSpec::min_radius). Circle: chord
//! 2 R sin(pi / N) between neighbours; sphere: N points of the spherical Fibonacci lattice, whose
//! smallest pairwise distance on the unit sphere is computed and scaled.
double swap_radius(const SwapSpec& spec);
//! Straight-line lower bound of the makespan [s]: the diameter at full speed, 2 R / v.
double swap_lower_bound(const SwapSpec& spec);
//! The scenario of one run (validate_scenario passes): centred at (0, 0, R + 1) for a sphere,
//! at height 1 m for a circle; duration 4 x the lower bound + 60 s, stopping once settled.
Scenario make_swap(const SwapSpec& spec);

//! What one run gives, checked from its trajectory.
struct SwapRun {
  bool success = false;          //!< formation reached, no pair closer than D at any instant
  bool collision = false;        //!< some pair closer than D at some instant (continuous_safety)
  double min_distance = 0.0;     //!< [m] over every instant (collision plane)
  double makespan = 0.0;         //!< [s] until the formation is reached (NaN if never)
  double path_ratio = 0.0;       //!< median over quadcopters of flown / straight-line length
  long fallback_steps = 0, steps = 0;  //!< quadcopter-steps with status fallback / all
  std::vector<float> step_us;    //!< every quadcopter-step's controller time [us]
};
SwapRun run_swap(const Scenario& scenario);

struct SwapOptions {
  std::vector<int> agents = {8, 16, 32, 64, 128, 256};
  std::vector<SwapShape> shapes = {SwapShape::kCircle};
  std::vector<Architecture> architectures = {Architecture::kDistributed, Architecture::kDecentralized};
  int runs = 10;                 //!< per cell
  double drop = 0.0, delay = 0.0;
  std::uint64_t seed = 1;        //!< run r of a cell uses seed + r
  int threads = 1;
  std::string out = "out/experiment_swap";
  std::function<void(int, int)> progress;  //!< (runs done, runs in all)
};

//! One row of swap.csv.
struct SwapCell {
  SwapShape shape = SwapShape::kCircle;
  int agents = 0;
  Architecture architecture = Architecture::kDistributed;
  double drop = 0.0, delay = 0.0;
  int runs = 0, successes = 0, collision_runs = 0;
  double radius = 0.0;                 //!< [m]
  double min_distance = 0.0;           //!< [m] over every run
  double makespan_median_s = 0.0;      //!< over the runs that reached the formation (NaN if none)
  double makespan_lower_bound_s = 0.0;
  double path_ratio_median = 0.0;
  double step_us_p99 = 0.0, step_us_max = 0.0;
  double fallback_share = 0.0;         //!< fallback quadcopter-steps / all
  std::string graph;  //!< swap_graph_name
};

//! Runs every cell (shapes x agents x architectures, `runs` runs each) on `threads` threads,
//! writes out/swap.csv and returns the cells (in that order).
std::vector<SwapCell> experiment_swap(const SwapOptions& options);
//! swap.csv's text; columns shape,agents,architecture,drop,delay,runs,successes,collision_runs,
//! min_distance,makespan_median_s,makespan_lower_bound_s,path_ratio_median,step_us_p99,
//! step_us_max,fallback_share,radius,graph.
std::string swap_csv(const std::vector<SwapCell>& cells);
//! The same as a table for a terminal.
std::string swap_table(const std::vector<SwapCell>& cells);

}  // namespace fmpc::sim
