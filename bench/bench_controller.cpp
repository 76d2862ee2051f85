// One control step (build + solve) on a recorded workload: Hp in {5, 15, 25}, Hu = min(10, Hp),
// 3 neighbours, 1 obstacle, every constraint on (issue 2 section 5, issue 4 section 1).
// Counters: median, p99 and max of the per-step wall time [us], measured step by step.
#include <fmpc/mpc/controller.hpp>
#include <fmpc/mpc/terms.hpp>
#include <fmpc/mpc/workload.hpp>

#include <Eigen/Cholesky>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

void report(benchmark::State& state, std::vector<double>& us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[std::min(us.size() - 1, static_cast<size_t>(0.99 * us.size()))];
  state.counters["max_us"] = us.back();
}

void run_workload(benchmark::State& state, fmpc::Formulation form) {
  const int hp = static_cast<int>(state.range(0));
  const fmpc::workload::Workload w = fmpc::workload::record(fmpc::workload::benchmark_settings(form, hp));
  std::vector<double> us;
  us.reserve(1 << 20);
  auto ctl = std::make_unique<fmpc::Controller>(w.settings, w.formation);
  size_t k = 0;
  for (auto _ : state) {
    if (k == w.steps.size()) {
      state.PauseTiming();
      ctl = std::make_unique<fmpc::Controller>(w.settings, w.formation);
      k = 0;
      state.ResumeTiming();
    }
    const fmpc::StepInput in = w.input(k++);
    const auto t0 = Clock::now();
    const fmpc::StepOutput& out = ctl->step(in);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(out.command.data());
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  report(state, us);
}

void BM_ControlStep(benchmark::State& state) { run_workload(state, fmpc::Formulation::kRobust); }
void BM_ControlStepPaper(benchmark::State& state) { run_workload(state, fmpc::Formulation::kPaper); }

// Lower bound: factor and solve the unconstrained 3Hu x 3Hu system of the same size.
void BM_UnconstrainedLLT(benchmark::State& state) {
  const int hp = static_cast<int>(state.range(0)), hu = std::min(10, hp), n = 3 * hu;
  const fmpc::terms::Horizon h(hp, hu, 0.1);
  const Eigen::MatrixXd PU = fmpc::terms::dense_pu(h);
  const Eigen::MatrixXd H = 2.0 * (10.0 * 0.5625 * PU.transpose() * PU + Eigen::MatrixXd::Identity(n, n));
  const Eigen::VectorXd f = Eigen::VectorXd::LinSpaced(n, -1.0, 1.0);
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  Eigen::VectorXd x(n);
  std::vector<double> us;
  us.reserve(1 << 20);
  for (auto _ : state) {
    const auto t0 = Clock::now();
    llt.compute(H);
    x = -f;
    llt.solveInPlace(x);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(x.data());
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  report(state, us);
}

}  // namespace

BENCHMARK(BM_ControlStep)->Arg(5)->Arg(15)->Arg(25)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ControlStepPaper)->Arg(5)->Arg(15)->Arg(25)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_UnconstrainedLLT)->Arg(5)->Arg(15)->Arg(25)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
