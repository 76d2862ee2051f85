#include <fmpc/mpc/workload.hpp>

#include <algorithm>
#include <random>

namespace fmpc::workload {

ControllerSettings benchmark_settings(Formulation formulation, int prediction_horizon) {
  ControllerSettings s;
  s.apply_formulation_defaults(formulation);
  s.prediction_horizon = prediction_horizon;
  s.control_horizon = std::min(10, prediction_horizon);
  s.collision.constraints = ConstraintMode::kBoth;
  s.connectivity.constraints = ConstraintMode::kBoth;
  s.connectivity.max_distance = 3.2;
  s.workspace.enabled = true;
  s.workspace.min = Eigen::Vector3d(-0.5, -0.5, 0.0);
  s.workspace.max = Eigen::Vector3d(2.5, 2.5, 3.0);
  return s;
}

Workload record(const ControllerSettings& settings, int steps) {
  Workload w;
  w.settings = settings;
  const std::vector<Eigen::Vector3d> starts = {{0, 0, 1}, {2, 0, 1}, {2, 2, 1}, {0, 2, 1}};
  const int n = 4;
  std::vector<Eigen::Vector3d> d(n);
  for (int i = 0; i < n; ++i) d[i] = starts[(i + 2) % n] - Eigen::Vector3d(1, 1, 1);  // go to the opposite corner
  w.obstacles = {Obstacle::cylinder(Eigen::Vector2d(1.0, 1.5), 0.1)};
  std::vector<Controller> ctl;
  for (int i = 0; i < n; ++i) {
    FormationData f;
    f.id = i;
    f.displacement = d[i];
    for (int j = 0; j < n; ++j)
      if (j != i) f.neighbours.push_back({j, d[j]});
    if (i == 0) w.formation = f;
    ctl.emplace_back(settings, f);
  }
  std::mt19937 rng(12345);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector3d> x = starts, u(n);
  std::vector<AgentMessage> last(n), fresh(n);
  for (int i = 0; i < n; ++i) last[i].id = i;
  const bool distributed = settings.architecture == Architecture::kDistributed;
  for (int k = 0; k < steps; ++k) {
    const double t = k * settings.period;
    for (int i = 0; i < n; ++i) {
      RecordedStep rs;
      rs.time = t;
      rs.position = x[i];
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        const Eigen::Vector3d p = x[j] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        AgentMessage m = last[j];
        m.stamp = t;
        m.position = p;
        if (!distributed) m.plan_length = 0;
        rs.messages.push_back(m);
        rs.sensed.push_back({j, p});
      }
      StepInput in;
      in.time = t;
      in.position = x[i];
      in.messages = rs.messages;
      in.sensed = rs.sensed;
      in.obstacles = w.obstacles;
      u[i] = ctl[i].step(in).command;
      fresh[i] = ctl[i].message(in);
      if (i == 0) w.steps.push_back(std::move(rs));
    }
    for (int i = 0; i < n; ++i) {
      last[i] = fresh[i];
      x[i] += settings.period * u[i];
    }
  }
  return w;
}

}  // namespace fmpc::workload
