#include <fmpc/sim/plant.hpp>
#ifdef FMPC_HAVE_MUJOCO
#include <fmpc/sim/mujoco_plant.hpp>
#endif

namespace fmpc::sim {

void KinematicPlant::reset(std::span<const Eigen::Vector3d> x0) { x_.assign(x0.begin(), x0.end()); }

void KinematicPlant::advance(std::span<const Eigen::Vector3d> commands, double dt) {
  for (size_t i = 0; i < x_.size(); ++i) x_[i] += dt * commands[i];  // Eq. 6
}

bool plant_available(const std::string& model) {
#ifdef FMPC_HAVE_MUJOCO
  if (model == "mujoco") return true;  // dyn/ rigid bodies (sim/src/mujoco_plant.cpp)
#endif
  return model == "kinematic";
}

void validate_dynamics([[maybe_unused]] const Scenario& scenario) {
#ifdef FMPC_HAVE_MUJOCO
  if (scenario.dynamics.model == "mujoco") mujoco_settings(scenario);
#endif
}

std::unique_ptr<Plant> make_plant(const Scenario& scenario) {
  std::unique_ptr<Plant> plant;
  if (scenario.dynamics.model == "kinematic") {
    plant = std::make_unique<KinematicPlant>();
#ifdef FMPC_HAVE_MUJOCO
  } else if (scenario.dynamics.model == "mujoco") {
    plant = std::make_unique<MujocoPlant>(scenario);
#endif
  } else {
    throw ScenarioError(scenario.source + ": dynamics.model: " + scenario.dynamics.model +
                        " is not available in this build");
  }
  std::vector<Eigen::Vector3d> x0;
  x0.reserve(scenario.agents.size());
  for (const auto& a : scenario.agents) x0.push_back(a.position);
  plant->reset(x0);
  return plant;
}

}  // namespace fmpc::sim
