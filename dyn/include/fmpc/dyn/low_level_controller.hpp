// The low-level cascade of one quadcopter: velocity setpoint -> desired acceleration (PI) ->
// collective thrust and desired attitude -> body torques (geometric attitude control on SO(3),
// Lee, Leok, McClamroch, CDC 2010) -> four rotor thrusts (mixer with saturation priorities).
// No allocation, no exceptions; every output is finite and within its documented bounds for
// finite inputs (non-finite inputs are treated as zero and reported).
#pragma once

#include "fmpc/dyn/params.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fmpc::dyn {

//! What the controller sees of its vehicle (possibly noisy).
struct VehicleState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();   //!< world [m]
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();   //!< world [m/s]
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  //!< body to world
  Eigen::Vector3d body_rate = Eigen::Vector3d::Zero();  //!< body frame [rad/s]
};

struct LowLevelOutput {
  Eigen::Vector4d rotor_thrusts = Eigen::Vector4d::Zero();  //!< commanded, in [f_min, f_max] [N]
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();   //!< desired, after saturation [m/s^2]
  double collective_thrust = 0.0;                          //!< [N]
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();        //!< desired body torque [N m]
  bool saturated = false;  //!< some limit (tilt, climb, thrust, rotor) was active
};

class LowLevelController {
 public:
  LowLevelController(const VehicleParams& vehicle, const LowLevelGains& gains, double dt);

  void reset();  //!< clears the velocity integral

  //! One period dt of the cascade from a velocity setpoint [m/s] (world), heading yaw [rad].
  //! acceleration_ff [m/s^2]: the setpoint's known slope, added to the velocity loop's output.
  LowLevelOutput update(const VehicleState& seen, const Eigen::Vector3d& velocity_setpoint,
                        double yaw = 0.0, const Eigen::Vector3d& acceleration_ff = Eigen::Vector3d::Zero());

  //! Position loop in front of update(): v_sp = K_p (p_ref - p) + v_ff, bounded per axis.
  Eigen::Vector3d position_loop(const VehicleState& seen, const Eigen::Vector3d& position_ref,
                                const Eigen::Vector3d& velocity_ff) const;

  //! Mixer: [T, Mx, My, Mz] -> rotor thrusts within limits. Priority: collective within its
  //! bounds, then roll/pitch torque (scaled down if needed), then yaw (scaled down first).
  Eigen::Vector4d mix(double thrust, const Eigen::Vector3d& torque, bool* saturated) const;

  //! The allocation matrix A: [T, Mx, My, Mz] = A f (4 x 4).
  const Eigen::Matrix4d& allocation() const { return allocation_; }
  //! Rotor positions in the body frame (3 x 4) [m] and yaw torque per newton of thrust (4) [m].
  const Eigen::Matrix<double, 3, 4>& rotor_positions() const { return rotor_positions_; }
  const Eigen::Vector4d& yaw_coefficients() const { return yaw_coefficients_; }

 private:
  VehicleParams vehicle_;
  LowLevelGains gains_;
  double dt_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();  //!< K_i * int(v_sp - v) [m/s^2]
  Eigen::Matrix4d allocation_;
  Eigen::Matrix4d allocation_inverse_;
  Eigen::Matrix<double, 3, 4> rotor_positions_;
  Eigen::Vector4d yaw_coefficients_;
  Eigen::Vector3d k_r_, k_w_;  //!< attitude gains per body axis [N m/rad], [N m s/rad]
};

//! Geometric attitude error e_R = 1/2 vee(R_d^T R - R^T R_d) (Lee et al. 2010, Eq. 10).
Eigen::Vector3d attitude_error(const Eigen::Matrix3d& rotation, const Eigen::Matrix3d& desired);

//! Desired rotation with body z along thrust_direction and heading yaw (Lee et al. 2010, Sec. IV).
Eigen::Matrix3d desired_rotation(const Eigen::Vector3d& thrust_direction, double yaw);

}  // namespace fmpc::dyn
