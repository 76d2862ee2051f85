// The vehicles the simulator flies: a Plant takes every quadcopter's velocity command and moves
// them over one control period. KinematicPlant is the paper's model (Eq. 6); dyn/ adds a MuJoCo
// rigid-body plant behind the same interface (dynamics: {model: mujoco, ...}).
#pragma once

#include <fmpc/sim/scenario.hpp>

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace fmpc::sim {

class Plant {
 public:
  virtual ~Plant() = default;
  //! Places the quadcopters at x0 (n), at rest.
  virtual void reset(std::span<const Eigen::Vector3d> x0) = 0;
  //! Applies commands (n) [m/s] for dt [s]. Must not allocate.
  virtual void advance(std::span<const Eigen::Vector3d> commands, double dt) = 0;
  //! Current positions (n) [m], valid until the next call.
  virtual std::span<const Eigen::Vector3d> positions() const = 0;
  //! Writes the plant's own outputs into a run folder (the rigid-body plant: vehicles.csv).
  virtual void write_outputs(const std::string& /*dir*/) const {}
};

//! Eq. 6: x_i(k+1) = x_i(k) + T u_i(k), exactly.
class KinematicPlant final : public Plant {
 public:
  void reset(std::span<const Eigen::Vector3d> x0) override;
  void advance(std::span<const Eigen::Vector3d> commands, double dt) override;
  std::span<const Eigen::Vector3d> positions() const override { return x_; }

 private:
  std::vector<Eigen::Vector3d> x_;  //!< (n) [m]
};

//! Whether this build can fly `model` ("kinematic" always; "mujoco" once dyn/ provides it).
bool plant_available(const std::string& model);
//! Checks the model's own keys (scenario.dynamics.options_yaml). Throws ScenarioError.
void validate_dynamics(const Scenario& scenario);
//! The plant of scenario.dynamics, reset to the scenario's start. Throws ScenarioError.
std::unique_ptr<Plant> make_plant(const Scenario& scenario);

}  // namespace fmpc::sim
