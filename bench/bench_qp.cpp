// Benchmarks of the QP solver on MPC-sized problems: n = 30 variables, 60 general rows and a box
// on every variable, with 0, 3 or 10 constraints active at the optimum (known by construction),
// beside an Eigen LLT factor-and-solve of the same 30 x 30 system (the lower bound).
//   BM_QpSolve/<k>          solve(H, ...): Cholesky + cold solve
//   BM_QpPreparedCold/<k>   solve_prepared(...) with H factored once at setup, cold
//   BM_QpPreparedWarm/<k>   solve_prepared(..., warm_start = true) along a sequence of nearby QPs
//   BM_LltSolve             Eigen::LLT compute + solve (n = 30)
//   BM_LltSolvePrepared     two triangular solves with a precomputed LLT (n = 30)
// Every problem set is generated from a fixed seed, so runs compare across commits.
#include <fmpc/qp/solver.hpp>

#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <limits>
#include <random>
#include <vector>

namespace {

constexpr int kN = 30, kM = 60, kSequence = 32;

struct Qp {
  Eigen::MatrixXd H, A;
  Eigen::VectorXd f, lb, ub, b;
};

//! A sequence of kSequence nearby QPs sharing H, A, bounds; optimum x* with `active` constraints
//! (rows and bounds alternately) active, multipliers in [0.5, 1.5]; f varies slightly.
std::vector<Qp> make_sequence(int active, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(kN, kN, [&] { return g(rng); });
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(M).householderQ() * Eigen::MatrixXd::Identity(kN, kN);
  Eigen::VectorXd eig(kN);
  for (int i = 0; i < kN; ++i) eig(i) = std::pow(1e3, uni(rng));
  Qp base;
  base.H = Q * eig.asDiagonal() * Q.transpose();
  base.H = 0.5 * (base.H + base.H.transpose()).eval();
  base.A = Eigen::MatrixXd::NullaryExpr(kM, kN, [&] { return g(rng); });
  const Eigen::VectorXd xs = Eigen::VectorXd::NullaryExpr(kN, [&] { return 0.5 * g(rng); });
  base.lb = xs.array() - 0.5 - Eigen::ArrayXd::NullaryExpr(kN, [&] { return uni(rng); });
  base.ub = xs.array() + 0.5 + Eigen::ArrayXd::NullaryExpr(kN, [&] { return uni(rng); });
  base.b = base.A * xs + Eigen::VectorXd::NullaryExpr(kM, [&] { return 0.2 + uni(rng); });
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(kM), mu = Eigen::VectorXd::Zero(kN);
  for (int k = 0; k < active; ++k) {
    if (k % 2 == 0) {
      base.b(k) = base.A.row(k).dot(xs);
      lambda(k) = 0.5 + uni(rng);
    } else {
      base.ub(k) = xs(k);
      mu(k) = 0.5 + uni(rng);
    }
  }
  const Eigen::VectorXd f0 = -(base.H * xs + base.A.transpose() * lambda + mu);
  std::vector<Qp> seq(kSequence, base);
  for (int s = 0; s < kSequence; ++s)
    seq[static_cast<size_t>(s)].f = f0 + 0.01 * Eigen::VectorXd::NullaryExpr(kN, [&] { return g(rng); });
  return seq;
}

void report(benchmark::State& state, const fmpc::qp::Solver& solver, long failures) {
  state.counters["active"] = solver.active_count();
  state.counters["iterations"] = solver.iterations();
  if (failures) state.SkipWithError("a solve was not optimal");
}

void BM_QpSolve(benchmark::State& state) {
  const auto seq = make_sequence(static_cast<int>(state.range(0)), 42);
  fmpc::qp::Solver solver(kN, kM);
  long failures = 0;
  size_t i = 0;
  for (auto _ : state) {
    const Qp& p = seq[i++ % seq.size()];
    failures += solver.solve(p.H, p.f, p.lb, p.ub, p.A, p.b) != fmpc::qp::Status::kOptimal;
    benchmark::DoNotOptimize(solver.x().data());
  }
  report(state, solver, failures);
}

void BM_QpPreparedCold(benchmark::State& state) {
  const auto seq = make_sequence(static_cast<int>(state.range(0)), 42);
  fmpc::qp::Solver solver(kN, kM);
  solver.prepare(seq[0].H);
  long failures = 0;
  size_t i = 0;
  for (auto _ : state) {
    const Qp& p = seq[i++ % seq.size()];
    failures += solver.solve_prepared(p.f, p.lb, p.ub, p.A, p.b) != fmpc::qp::Status::kOptimal;
    benchmark::DoNotOptimize(solver.x().data());
  }
  report(state, solver, failures);
}

void BM_QpPreparedWarm(benchmark::State& state) {
  const auto seq = make_sequence(static_cast<int>(state.range(0)), 42);
  fmpc::qp::Solver solver(kN, kM);
  solver.prepare(seq[0].H);
  long failures = 0;
  size_t i = 0;
  for (auto _ : state) {
    const Qp& p = seq[i++ % seq.size()];
    failures += solver.solve_prepared(p.f, p.lb, p.ub, p.A, p.b, true) != fmpc::qp::Status::kOptimal;
    benchmark::DoNotOptimize(solver.x().data());
  }
  report(state, solver, failures);
}

void BM_QpPrepare(benchmark::State& state) {
  const auto seq = make_sequence(0, 42);
  fmpc::qp::Solver solver(kN, kM);
  for (auto _ : state) benchmark::DoNotOptimize(solver.prepare(seq[0].H));
}

void BM_LltSolve(benchmark::State& state) {
  const auto seq = make_sequence(0, 42);
  Eigen::LLT<Eigen::MatrixXd> llt(kN);
  Eigen::VectorXd x(kN);
  size_t i = 0;
  for (auto _ : state) {
    const Qp& p = seq[i++ % seq.size()];
    llt.compute(p.H);
    x = p.f;
    llt.solveInPlace(x);
    benchmark::DoNotOptimize(x.data());
  }
}

void BM_LltSolvePrepared(benchmark::State& state) {
  const auto seq = make_sequence(0, 42);
  Eigen::LLT<Eigen::MatrixXd> llt(seq[0].H);
  Eigen::VectorXd x(kN);
  size_t i = 0;
  for (auto _ : state) {
    x = seq[i++ % seq.size()].f;
    llt.solveInPlace(x);
    benchmark::DoNotOptimize(x.data());
  }
}

double max_of(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }

}  // namespace

BENCHMARK(BM_QpSolve)->Arg(0)->Arg(3)->Arg(10)->Unit(benchmark::kMicrosecond)->ComputeStatistics("max", max_of);
BENCHMARK(BM_QpPreparedCold)->Arg(0)->Arg(3)->Arg(10)->Unit(benchmark::kMicrosecond)->ComputeStatistics("max", max_of);
BENCHMARK(BM_QpPreparedWarm)->Arg(0)->Arg(3)->Arg(10)->Unit(benchmark::kMicrosecond)->ComputeStatistics("max", max_of);
BENCHMARK(BM_QpPrepare)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LltSolve)->Unit(benchmark::kMicrosecond)->ComputeStatistics("max", max_of);
BENCHMARK(BM_LltSolvePrepared)->Unit(benchmark::kMicrosecond)->ComputeStatistics("max", max_of);
BENCHMARK_MAIN();
