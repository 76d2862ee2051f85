// Cost of the rigid-body physics plus low-level control: one advance() of 0.1 s (the MPC period
// T) for N quadcopters, physics at 1 ms, controllers at 2 ms. The counter
// `cpu_us_per_vehicle_s` is the CPU time per quadcopter per simulated second of flight;
// `realtime_vehicles_per_core` is how many quadcopters one core simulates in real time (physics and
// low-level control only, no MPC). Google Benchmark prints the inverted rate with an "s" suffix:
// "cpu_us_per_vehicle_s=1.39ks" reads 1.39 thousand microseconds per vehicle-second.
#include "fmpc/dyn/rigid_body_swarm.hpp"

#include <benchmark/benchmark.h>

#ifdef FMPC_BENCH_WITH_SIM
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>
#endif

namespace {

using fmpc::dyn::FeedMode;
using fmpc::dyn::RigidBodySwarm;
using fmpc::dyn::SwarmSettings;

void run(benchmark::State& state, const SwarmSettings& settings) {
  const int n = static_cast<int>(state.range(0));
  RigidBodySwarm swarm(n, settings);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = Eigen::Vector3d(1.0 * (i % 8), 1.0 * (i / 8), 1.0);
  swarm.reset(p);
  Eigen::Matrix3Xd u = Eigen::Matrix3Xd::Zero(3, n);
  long k = 0;
  for (auto _ : state) {
    // A slowly rotating velocity command, so the controllers work (same sequence every run).
    const double a = 0.05 * static_cast<double>(k++);
    u.row(0).setConstant(0.5 * std::cos(a));
    u.row(1).setConstant(0.5 * std::sin(a));
    benchmark::DoNotOptimize(swarm.advance(u, 0.1));
  }
  const double simulated = 0.1 * static_cast<double>(state.iterations()) * n;  // vehicle-seconds
  state.counters["cpu_us_per_vehicle_s"] = benchmark::Counter(
      simulated * 1e-6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["realtime_vehicles_per_core"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}

void BM_VelocityFeed(benchmark::State& state) { run(state, SwarmSettings{}); }
void BM_PositionFeed(benchmark::State& state) {
  SwarmSettings s;
  s.feed = FeedMode::kPosition;
  run(state, s);
}
void BM_VelocityFeedWindNoise(benchmark::State& state) {
  SwarmSettings s;
  s.disturbances.wind = {1.0, 0.0, 0.0};
  s.disturbances.gust_stddev = 0.5;
  s.disturbances.position_noise = 0.01;
  s.disturbances.velocity_noise = 0.01;
  s.disturbances.attitude_noise = 0.01;
  run(state, s);
}
void BM_VelocityFeedRk4(benchmark::State& state) {
  SwarmSettings s;
  s.rk4 = true;
  run(state, s);
}

BENCHMARK(BM_VelocityFeed)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PositionFeed)->Arg(4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VelocityFeedWindNoise)->Arg(4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_VelocityFeedRk4)->Arg(4)->Unit(benchmark::kMillisecond);

#ifdef FMPC_BENCH_WITH_SIM
// The whole loop on one core: every quadcopter's MPC (phase 1) and the plant (phase 2), on the
// generated swarm of `fmpc bench swarm` (sim/swarm.hpp). `realtime_factor` = T / step time:
// >= 1 means N quadcopters with their controllers fly in real time on one core.
void swarm_with_controllers(benchmark::State& state, const char* model) {
  fmpc::sim::SwarmSpec spec;
  spec.agents = static_cast<int>(state.range(0));
  fmpc::sim::Scenario sc = fmpc::sim::make_swarm(spec);
  sc.dynamics.model = model;
  sc.duration = 1000.0;  // 10000 steps: more than the fixed iteration count below
  fmpc::sim::SimulatorOptions opt;
  opt.record = false;
  fmpc::sim::Simulator sim(sc, opt);
  for (int k = 0; k < 5; ++k) sim.step();  // warm-up
  for (auto _ : state) sim.step();
  state.counters["realtime_factor"] =
      benchmark::Counter(sc.dt * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
void BM_SwarmMpcRigidBody(benchmark::State& state) { swarm_with_controllers(state, "mujoco"); }
void BM_SwarmMpcKinematic(benchmark::State& state) { swarm_with_controllers(state, "kinematic"); }
BENCHMARK(BM_SwarmMpcRigidBody)->Arg(4)->Arg(16)->Arg(64)->Arg(128)->Iterations(100)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SwarmMpcKinematic)->Arg(4)->Arg(16)->Arg(64)->Arg(128)->Iterations(100)->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
