// The swarm simulator: one Controller per quadcopter, a Plant, and the messages between them.
//
// Step semantics (docs/simulation.md), synchronous and two-phase like the network runtime:
//   at step k (t_k = k dt), every quadcopter i receives, for each graph neighbour j, the message
//   {id j, stamp t_k, position x_j(k) + noise, plan_stamp t_{k-1}, plan U_j*(k-1)} (no plan in the
//   decentralized architecture, nor at k = 0) and senses the other quadcopters within the sensing
//   radius (noisy positions); then ALL compute u_i(k) (phase 1), then all move (phase 2).
// Noise is a pure function of (seed, k, receiver, sender), so a run does not depend on the number
// of threads or the order of queries: same scenario and seed, same trajectory.
#pragma once

#include <fmpc/mpc/controller.hpp>
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/trajectory.hpp>

#include <functional>
#include <memory>
#include <span>

namespace fmpc::sim {

class PlanSink;  // predicted.hpp

struct SimulatorOptions {
  int threads = 1;         //!< worker threads for phase 1 (1 = the calling thread only)
  bool record = true;      //!< keep a Trajectory
  int record_every = 1;    //!< record steps 0, N, 2N, ... (and the last one)
  bool brute_force = false;  //!< sensing by scanning everyone instead of the spatial grid (tests)
  //! Called with every controller input just before the step (tests, tracing); null = none.
  //! Runs on the worker threads: keep it thread-safe or use threads = 1.
  std::function<void(int agent, const StepInput& input)> observer;
  //! Receives every QP the controllers form (fmpc run --dump-qp); not owned; null = none.
  QpSink* qp_sink = nullptr;
  //! Receives every controller's predicted positions (fmpc run: predicted.f32); not owned; null = none.
  PlanSink* plan_sink = nullptr;
  //! true: the constructor checks the scenario (validate_scenario), as one built or edited in code
  //! needs. false: the caller has, or load_scenario has, so its values are not checked twice.
  bool check_scenario = true;
  //! false: solve_us is the controller's own wall time (StepOutput::solve_us). true: it is the
  //! CPU time of the worker thread over the controller step (CLOCK_THREAD_CPUTIME_ID), which a
  //! loaded machine does not inflate by preemption (fmpc experiment swap reports it).
  bool cpu_time = false;
};

class Simulator {
 public:
  //! Builds one controller per controlled quadcopter (setup allocates). Throws ScenarioError
  //! (options.check_scenario: an invalid scenario).
  explicit Simulator(const Scenario& scenario, SimulatorOptions options = {});
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const Scenario& scenario() const;
  int step_index() const;      //!< k: positions() is x(k)
  double time() const;         //!< t_k [s]
  std::span<const Eigen::Vector3d> positions() const;   //!< (n) x(k) [m]

  //! Phase 1: every quadcopter computes u(k) from x(k) and the plans of step k-1.
  void compute();
  std::span<const Eigen::Vector3d> commands() const;    //!< (n) u(k) [m/s] after compute()
  std::span<const AgentStatus> statuses() const;        //!< (n)
  std::span<const float> solve_us() const;              //!< (n) [us]
  //! Phase 2: the plant applies u(k) for dt; k -> k + 1.
  void advance();
  //! compute(), record, advance(). Returns false (without advancing) once the run is over:
  //! k reached the scenario's steps(), or it converged and settled with stop_when_settled.
  bool step();
  //! Steps to the end; returns the trajectory.
  const Trajectory& run();
  bool finished() const;
  const Trajectory& trajectory() const;
  //! The vehicles (kinematic or rigid-body): for their own outputs and for rendering.
  const Plant& plant() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! The noise the simulator adds to x_j(k) when quadcopter `receiver` measures quadcopter `sender`
//! at step k (its message's position, and its sensed one): noise.position_stddev * N(0, I3) [m], a
//! pure function of (seed, k, receiver, sender), so another simulator can pass the same messages.
Eigen::Vector3d measurement_noise(const Scenario& scenario, int step, int receiver, int sender);

//! max over pairs |(x_i - d_i) - (x_j - d_j)| [m]: the formation error (0 = formation reached).
double formation_error(std::span<const Eigen::Vector3d> positions, const std::vector<AgentSpec>& agents);
//! Issue 14: the same with the displacements `d` (n) in force; with a leader L (not null), max
//! over the controlled quadcopters of |x_i - d_i - L| (each within it of L + its slot's d).
double formation_error(std::span<const Eigen::Vector3d> positions, std::span<const Eigen::Vector3d> d,
                       const std::vector<AgentSpec>& agents, const Eigen::Vector3d* leader);

}  // namespace fmpc::sim
