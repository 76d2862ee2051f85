#include <fmpc/sim/agents.hpp>
#include <fmpc/sim/simulator.hpp>

#include <algorithm>

namespace fmpc::sim {

std::vector<std::vector<Eigen::Vector3d>> scenario_references(const Scenario& sc) {
  if (sc.controller.reference != ReferenceKind::kPredefined) return {};
  return scenario_references(sc, Mission(sc));
}

std::vector<std::vector<Eigen::Vector3d>> scenario_references(const Scenario& sc, const Mission& mission) {
  if (sc.controller.reference != ReferenceKind::kPredefined) return {};
  std::vector<Eigen::Vector3d> z0;  // Eq. 33 starts from z(0) = x(0) - d
  for (const auto& a : sc.agents) z0.push_back(a.position - a.displacement);
  const int steps = sc.steps() + sc.controller.prediction_horizon + 1;
  if (!mission.has_leader()) return fmpc::predefined_references(sc.adjacency, z0, sc.dt, sc.reference_step, steps);
  // Eq. 33 extended: the leader's whole path, known in advance from the events.
  const std::vector<Eigen::Vector3d> leader = mission.leader_track(steps, sc.dt);
  std::vector<double> gains(sc.size());
  for (int i = 0; i < sc.size(); ++i) gains[i] = mission.gain(i);
  return fmpc::predefined_references(sc.adjacency, z0, sc.dt, sc.reference_step, steps, leader, gains);
}

bool apply_formation(Controller& controller, const Mission& mission, std::vector<Eigen::Vector3d>& scratch) {
  const FormationData& f = controller.formation();
  const auto d = mission.displacements();
  scratch.resize(f.neighbours.size());
  for (size_t a = 0; a < f.neighbours.size(); ++a) scratch[a] = d[f.neighbours[a].id];
  return controller.set_displacements(d[f.id], scratch);
}

LeaderInput leader_input(const Mission& mission, int i, double t, double dt, std::span<Eigen::Vector3d> path) {
  const double g = mission.gain(i);
  if (!(g > 0.0)) return {};
  mission.preview(t, dt, path);
  return {path, g};
}

double mission_formation_error(const Scenario& sc, const Mission& mission, double t, std::span<const Eigen::Vector3d> x) {
  if (!mission.enabled()) return formation_error(x, sc.agents);
  const Eigen::Vector3d leader = mission.leader(t);
  return formation_error(x, mission.displacements(), sc.agents, mission.has_leader() ? &leader : nullptr);
}

bool mission_done(const Mission& mission, double t) {
  return mission.applied() == static_cast<int>(mission.events().size()) && (!mission.has_leader() || mission.arrived(t));
}

FormationData formation_data(const Scenario& sc, int i, const std::vector<std::vector<Eigen::Vector3d>>& references) {
  FormationData f;
  f.id = i;
  f.displacement = sc.agents[i].displacement;
  for (int j : sc.neighbours(i)) f.neighbours.push_back({j, sc.agents[j].displacement});
  if (!references.empty()) f.predefined_reference = references[i];
  return f;
}

std::span<const NearestFirst::Candidate> NearestFirst::pick(int max) {
  const size_t keep = std::min(candidates_.size(), static_cast<size_t>(std::max(0, max)));
  std::partial_sort(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(keep), candidates_.end());
  return {candidates_.data(), keep};
}

std::span<const NearestFirst::Candidate> NearestFirst::pick(int max, double always_within, int cap) {
  int within = 0;
  for (const Candidate& c : candidates_) within += c.distance <= always_within;
  return pick(std::min(std::max(max, within), std::max(0, cap)));
}

int sensing_capacity(const ControllerSettings& s) { return safety_sensing_capacity(s); }

std::span<const NearestFirst::Candidate> pick_sensed(NearestFirst& nearby, const ControllerSettings& s) {
  if (s.formulation != Formulation::kRobust) return nearby.pick(s.max_sensed);
  return nearby.pick(s.max_sensed, safety_reach(s), sensing_capacity(s));
}

bool SettleRule::update(const Scenario& sc, std::span<const Eigen::Vector3d> positions, std::span<const Eigen::Vector3d> commands) {
  if (!sc.success.stop_when_settled) return false;
  return update(sc, formation_error(positions, sc.agents), commands, true);
}

bool SettleRule::update(const Scenario& sc, double error, std::span<const Eigen::Vector3d> commands, bool may_stop) {
  if (!sc.success.stop_when_settled) return false;
  double speed = 0.0;
  for (const auto& u : commands) speed = std::max(speed, u.cwiseAbs().maxCoeff());
  if (may_stop && speed <= sc.success.settle_speed && error <= sc.success.formation_tolerance)
    ++settled_;
  else
    settled_ = 0;
  return settled_ >= sc.success.settle_steps;
}

}  // namespace fmpc::sim
