// The rigid-body plant: `dynamics: {model: mujoco, ...}` flies the scenario's quadcopters as
// MuJoCo rigid bodies (dyn/) behind the Plant interface, so the same controller flies the same
// way in `fmpc run` and in the `fmpc world` process. Built when the build has fmpc_dyn
// (FMPC_WITH_MUJOCO; then FMPC_HAVE_MUJOCO is defined). Owned by the dyn developer.
#pragma once

#include <fmpc/dyn/rigid_body_swarm.hpp>
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/scenario.hpp>

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

namespace fmpc::sim {

//! The rigid-body settings of scenario.dynamics (keys in docs/scenario.md, "dynamics"). Throws
//! ScenarioError naming the file and the key ("dynamics.vehicle.mass: ...").
dyn::SwarmSettings mujoco_settings(const Scenario& scenario);

class MujocoPlant final : public Plant {
 public:
  //! Setup allocates: the swarm and a record of every step of the scenario. Throws ScenarioError.
  explicit MujocoPlant(const Scenario& scenario);

  //! At rest, level, hover thrust; uncontrolled quadcopters hold their start (Sec. 4.3 anchor).
  void reset(std::span<const Eigen::Vector3d> x0) override;
  //! Holds the commands for dt; records attitude, rotor thrusts, velocity, wind. No allocation.
  void advance(std::span<const Eigen::Vector3d> commands, double dt) override;
  std::span<const Eigen::Vector3d> positions() const override { return positions_; }
  //! vehicles.csv: one row per quadcopter per physics record (every control step).
  void write_outputs(const std::string& dir) const override;

  const dyn::RigidBodySwarm& swarm() const { return swarm_; }
  dyn::RigidBodySwarm& swarm() { return swarm_; }
  int records() const { return records_; }           //!< steps recorded since reset (0 = initial state)
  //! Recorded state of record r: position (3 x N), attitude (4 x N), rotor thrusts (4 x N).
  void recorded(int r, Eigen::Matrix3Xd& position, Eigen::Matrix4Xd& attitude, Eigen::Matrix4Xd& thrust) const;
  //! Recorded true velocity of quadcopter i at record r [m/s].
  Eigen::Vector3d recorded_velocity(int r, int i) const {
    return log_.col(static_cast<Eigen::Index>(r) * swarm_.size() + i).segment<3>(11);
  }
  //! Counts of dyn::StepStatus over the run (index = status).
  const std::vector<int>& status_counts() const { return status_counts_; }

 private:
  void record();

  std::vector<bool> controlled_;
  dyn::RigidBodySwarm swarm_;
  std::vector<Eigen::Vector3d> positions_;   //!< (n) [m]
  Eigen::Matrix3Xd commands_;                //!< (3 x n) [m/s]
  //! Per record and quadcopter: x y z qw qx qy qz f0 f1 f2 f3 vx vy vz (14 x (records * n)).
  Eigen::MatrixXd log_;
  Eigen::Matrix3Xd wind_log_;                //!< (3 x records) [m/s]
  std::vector<int> saturated_log_;           //!< (records) saturated low-level updates in the step
  int capacity_ = 0;                         //!< records the log holds
  int records_ = 0;
  double dt_ = 0.1;
  std::vector<int> status_counts_;
};

}  // namespace fmpc::sim
