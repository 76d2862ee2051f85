// fmpc bench step [--json FILE] [--reps R]: the full control step (reference, H, f, constraints,
// solve, output) on the recorded workload of fmpc/mpc/workload.hpp (quadcopter 0 of four crossing
// a square's diagonals around a column: 3 neighbours, 1 obstacle, every constraint on), robust and
// paper formulations, Hp in {5, 15, 25}, Hu = min(10, Hp), and the unconstrained LLT solve of the
// same size in the same run. Prints median and p99 [us]; --json writes
// {"step_us": {"5": {"median":..,"p99":..}, ...}, "paper_step_us": {...}, "llt_us": {...}}, and
// "paper_feasible_step_us": the paper formulation on the same crossing without the workspace box
// and with E = 4.5 (its QPs stay feasible at Hp 5 and 15; on the main workload 18 of 200 paper
// steps are relaxed at Hp 15, every one at Hp 25).
#include "args.hpp"
#include "commands.hpp"

#include <fmpc/mpc/controller.hpp>
#include <fmpc/mpc/terms.hpp>
#include <fmpc/mpc/workload.hpp>

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>

namespace fmpc::app {
namespace {

using Clock = std::chrono::steady_clock;

struct Stats {
  double median = 0, p99 = 0, max = 0;
};

Stats stats(std::vector<double> us) {
  Stats s;
  if (us.empty()) return s;
  std::sort(us.begin(), us.end());
  s.median = us[us.size() / 2];
  s.p99 = us[std::min(us.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(us.size())))];
  s.max = us.back();
  return s;
}

Stats time_steps(Formulation form, int hp, int reps, bool feasible_variant = false) {
  ControllerSettings settings = workload::benchmark_settings(form, hp);
  if (feasible_variant) {
    // Second paper-formulation line (issue 4 allows it, clearly labelled): the same crossing
    // without the workspace box and with E = 4.5, where the literal paper's QPs stay feasible
    // (as in the test FastPathEqualsThePlainPathOnTheSameQPs), so its steps are typical ones.
    settings.workspace.enabled = false;
    settings.connectivity.max_distance = 4.5;
  }
  const workload::Workload w = workload::record(settings);
  std::vector<double> us;
  us.reserve(static_cast<size_t>(reps) * w.steps.size());
  for (int r = 0; r < reps; ++r) {
    Controller ctl(w.settings, w.formation);
    for (size_t k = 0; k < w.steps.size(); ++k) {
      const StepInput in = w.input(k);
      const auto t0 = Clock::now();
      const StepOutput& out = ctl.step(in);
      const auto t1 = Clock::now();
      if (!out.command.allFinite()) throw std::runtime_error("bench step: non-finite command");
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
  }
  return stats(std::move(us));
}

Stats time_llt(int hp, int reps) {
  const int hu = std::min(10, hp), n = 3 * hu;
  const terms::Horizon h(hp, hu, 0.1);
  const Eigen::MatrixXd PU = terms::dense_pu(h);
  const Eigen::MatrixXd H = 2.0 * (10.0 * 0.5625 * PU.transpose() * PU + Eigen::MatrixXd::Identity(n, n));
  const Eigen::VectorXd f = Eigen::VectorXd::LinSpaced(n, -1.0, 1.0);
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  Eigen::VectorXd x(n);
  std::vector<double> us;
  double sink = 0;
  for (int r = 0; r < reps * 200; ++r) {
    const auto t0 = Clock::now();
    llt.compute(H);
    x = -f;
    llt.solveInPlace(x);
    const auto t1 = Clock::now();
    sink += x(0);
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  if (!std::isfinite(sink)) throw std::runtime_error("bench step: LLT failed");
  return stats(std::move(us));
}

}  // namespace

int cmd_bench_step(const Args& args) {
  const ArgParser p(args, {"--json", "--reps"}, {});
  if (!p.positionals().empty()) throw std::invalid_argument("usage: fmpc bench step [--json FILE] [--reps R]");
  const long reps = p.integer("--reps", 20);
  if (reps < 1) throw std::invalid_argument("option --reps: " + std::to_string(reps) + " should be >= 1");
  const auto json_out = p.value("--json");
  std::ofstream json_file;
  if (json_out) {
    json_file.open(*json_out);
    if (!json_file) throw std::invalid_argument("option --json: cannot write '" + *json_out + "'");
  }
  nlohmann::json j;
  std::printf("%-28s %6s %10s %10s %10s\n", "benchmark", "Hp", "median_us", "p99_us", "max_us");
  for (int hp : {5, 15, 25}) {
    const std::string key = std::to_string(hp);
    const Stats robust = time_steps(Formulation::kRobust, hp, static_cast<int>(reps));
    const Stats paper = time_steps(Formulation::kPaper, hp, static_cast<int>(reps));
    const Stats paper_feasible = time_steps(Formulation::kPaper, hp, static_cast<int>(reps), true);
    const Stats llt = time_llt(hp, static_cast<int>(reps));
    for (auto [name, s, field] : {std::tuple{"step (robust)", robust, "step_us"}, std::tuple{"step (paper)", paper, "paper_step_us"},
                                  std::tuple{"step (paper, E 4.5, no box)", paper_feasible, "paper_feasible_step_us"},
                                  std::tuple{"unconstrained LLT", llt, "llt_us"}}) {
      std::printf("%-28s %6d %10.2f %10.2f %10.2f\n", name, hp, s.median, s.p99, s.max);
      j[field][key] = {{"median", s.median}, {"p99", s.p99}, {"max", s.max}};
    }
  }
  if (json_out) json_file << j.dump(2) << "\n";
  return 0;
}

}  // namespace fmpc::app
