// A deterministic workload of control steps for benchmarks (bench/bench_controller.cpp and
// `fmpc bench step`): the inputs that quadcopter 0 received in a recorded lockstep closed loop of
// four quadcopters crossing a 2 m square's diagonals around one column (3 neighbours, 1 obstacle,
// every constraint on). Replaying them through a fresh controller gives the same problems every run.
#pragma once

#include <fmpc/mpc/controller.hpp>

#include <vector>

namespace fmpc::workload {

struct RecordedStep {
  double time = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::vector<AgentMessage> messages;
  std::vector<SensedAgent> sensed;
};

struct Workload {
  ControllerSettings settings;
  FormationData formation;          //!< quadcopter 0
  std::vector<Obstacle> obstacles;
  std::vector<RecordedStep> steps;

  //! The controller input of recorded step k (views into this workload: keep it alive).
  StepInput input(size_t k) const {
    const RecordedStep& r = steps[k];
    StepInput in;
    in.time = r.time;
    in.position = r.position;
    in.messages = r.messages;
    in.sensed = r.sensed;
    in.obstacles = obstacles;
    return in;
  }
};

//! Settings of the benchmark: formulation, Hp, Hu = min(10, Hp), all constraints on, workspace box.
ControllerSettings benchmark_settings(Formulation formulation, int prediction_horizon);

//! Records `steps` lockstep steps (noise 0.01 m, seed fixed) with those settings.
Workload record(const ControllerSettings& settings, int steps = 200);

}  // namespace fmpc::workload
