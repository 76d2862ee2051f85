#include <fmpc/sim/agents.hpp>
#include <fmpc/sim/simulator.hpp>

#include <algorithm>

namespace fmpc::sim {

std::vector<std::vector<Eigen::Vector3d>> scenario_references(const Scenario& sc) {
  if (sc.controller.reference != ReferenceKind::kPredefined) return {};
  std::vector<Eigen::Vector3d> z0;  // Eq. 33 starts from z(0) = x(0) - d
  for (const auto& a : sc.agents) z0.push_back(a.position - a.displacement);
  return fmpc::predefined_references(sc.adjacency, z0, sc.dt, sc.reference_step, sc.steps() + sc.controller.prediction_horizon + 1);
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
  double speed = 0.0;
  for (const auto& u : commands) speed = std::max(speed, u.cwiseAbs().maxCoeff());
  if (speed <= sc.success.settle_speed && formation_error(positions, sc.agents) <= sc.success.formation_tolerance)
    ++settled_;
  else
    settled_ = 0;
  return settled_ >= sc.success.settle_steps;
}

}  // namespace fmpc::sim
