// The paper's Section 4 experiments as batches of independent runs: Table 1 (evasion success by
// constraint type and architecture), the prediction-horizon study and the reference comparison.
// Runs are spread over threads (one simulator per run); results do not depend on the thread count.
#pragma once

#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/scenario.hpp>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace fmpc::sim {

//! What an experiment keeps of one run.
struct RunResult {
  bool success = false;
  bool converged = false;
  int collisions = 0;
  double min_agent_distance = 0.0;      //!< [m]
  std::optional<double> min_obstacle_clearance;
  double command_roughness = 0.0;       //!< [m/s]
  double final_formation_error = 0.0;   //!< [m]
  double final_time = 0.0;              //!< [s] (early stop once settled)
  std::vector<double> path_length;      //!< (n) [m]
  std::vector<float> solve_us;          //!< every controlled quadcopter-step [us] (if asked)
};

//! One run: simulate to the end (or settled) and summarise.
RunResult run_one(const Scenario& scenario, bool keep_solve_times = false);

//! Runs make(0) .. make(count - 1) on `threads` threads; progress(done, count) after each run
//! (from any thread, serialised). Results are in index order.
std::vector<RunResult> run_many(int count, const std::function<Scenario(int)>& make, int threads, bool keep_solve_times,
                                const std::function<void(int, int)>& progress = {});

struct ExperimentOptions {
  int runs = 0;                 //!< runs per cell (0: the experiment's default)
  int threads = 1;
  std::string out;              //!< folder for the CSV
  std::string scenarios;        //!< folder of the base scenario files
  std::vector<int> agents;      //!< table1: agent counts (empty: 2, 3, 4, 6, 8)
  std::vector<std::string> formulations;  //!< table1: paper, robust (empty: both)
  std::function<void(int, int)> progress;
};

//! Table 1 cell: paper success rate [%] for (agents, architecture, constraints), if the paper has it.
std::optional<double> paper_table1(int agents, Architecture architecture, ConstraintMode constraints);

//! The experiments: each writes its CSV into options.out and returns the text table to print.
std::string experiment_table1(const ExperimentOptions& options);
std::string experiment_horizon(const ExperimentOptions& options);
std::string experiment_reference(const ExperimentOptions& options);

}  // namespace fmpc::sim
