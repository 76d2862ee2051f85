#include "fmpc/dyn/low_level_controller.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace fmpc::dyn {
namespace {

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

Eigen::Vector3d vee(const Eigen::Matrix3d& s) { return {s(2, 1), s(0, 2), s(1, 0)}; }

// Largest s in [0, 1] with lo <= base + s * delta <= hi for every rotor (base within bounds).
double largest_scale(const Eigen::Vector4d& base, const Eigen::Vector4d& delta, double lo, double hi) {
  double s = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (delta[i] > 1e-15) s = std::min(s, (hi - base[i]) / delta[i]);
    else if (delta[i] < -1e-15) s = std::min(s, (lo - base[i]) / delta[i]);
  }
  return std::clamp(s, 0.0, 1.0);
}

}  // namespace

Eigen::Vector3d attitude_error(const Eigen::Matrix3d& rotation, const Eigen::Matrix3d& desired) {
  // Lee et al. 2010, Eq. 10: e_R = 1/2 (R_d^T R - R^T R_d)^vee.
  return 0.5 * vee(desired.transpose() * rotation - rotation.transpose() * desired);
}

Eigen::Matrix3d desired_rotation(const Eigen::Vector3d& thrust_direction, double yaw) {
  const Eigen::Vector3d b3 = thrust_direction.normalized();
  const Eigen::Vector3d b1c(std::cos(yaw), std::sin(yaw), 0.0);
  Eigen::Vector3d b2 = b3.cross(b1c);
  if (b2.norm() < 1e-6) {  // thrust along the heading (90 deg tilt): use the lateral axis instead
    const Eigen::Vector3d b2c(-std::sin(yaw), std::cos(yaw), 0.0);
    b2 = b2c - b2c.dot(b3) * b3;
  }
  b2.normalize();
  Eigen::Matrix3d r;
  r.col(0) = b2.cross(b3);
  r.col(1) = b2;
  r.col(2) = b3;
  return r;
}

LowLevelController::LowLevelController(const VehicleParams& vehicle, const LowLevelGains& gains, double dt)
    : vehicle_(vehicle), gains_(gains), dt_(dt) {
  const double kx = vehicle.arm_x, ky = vehicle.arm_y, c = vehicle.yaw_moment_coefficient;
  // Same rotor order and spin directions as swarm_mjcf().
  rotor_positions_ << kx, kx, -kx, -kx,  //
      -ky, ky, ky, -ky,                  //
      0.0, 0.0, 0.0, 0.0;
  yaw_coefficients_ << -c, c, -c, c;
  // Thrust f_i along body z at r_i: torque r_i x (0, 0, f_i) = (y_i f_i, -x_i f_i, 0) plus the
  // rotor drag torque c_i f_i about z.
  for (int i = 0; i < 4; ++i) {
    allocation_(0, i) = 1.0;
    allocation_(1, i) = rotor_positions_(1, i);
    allocation_(2, i) = -rotor_positions_(0, i);
    allocation_(3, i) = yaw_coefficients_[i];
  }
  allocation_inverse_ = allocation_.inverse();
  const Eigen::Vector3d w(gains.attitude_frequency, gains.attitude_frequency, gains.yaw_frequency);
  const Eigen::Vector3d z(gains.attitude_damping, gains.attitude_damping, gains.yaw_damping);
  k_r_ = vehicle.inertia.cwiseProduct(w.cwiseProduct(w));
  k_w_ = 2.0 * vehicle.inertia.cwiseProduct(z.cwiseProduct(w));
}

void LowLevelController::reset() { integral_.setZero(); }

Eigen::Vector3d LowLevelController::position_loop(const VehicleState& seen, const Eigen::Vector3d& position_ref,
                                                  const Eigen::Vector3d& velocity_ff) const {
  Eigen::Vector3d v = gains_.position_gain * (position_ref - seen.position) + velocity_ff;
  if (!finite(v)) v.setZero();
  const double lim = gains_.max_velocity_setpoint;
  return v.cwiseMax(-lim).cwiseMin(lim);
}

Eigen::Vector4d LowLevelController::mix(double thrust, const Eigen::Vector3d& torque, bool* saturated) const {
  const double lo = vehicle_.rotor_thrust_min, hi = vehicle_.rotor_thrust_max;
  bool sat = false;
  const double t = std::clamp(thrust, 4.0 * lo, 4.0 * hi);
  sat = sat || t != thrust;
  const Eigen::Vector4d base = allocation_inverse_.col(0) * t;
  const Eigen::Vector4d roll_pitch = allocation_inverse_.col(1) * torque.x() + allocation_inverse_.col(2) * torque.y();
  const Eigen::Vector4d yaw = allocation_inverse_.col(3) * torque.z();
  const double s = largest_scale(base, roll_pitch, lo, hi);
  const Eigen::Vector4d with_rp = base + s * roll_pitch;
  const double y = largest_scale(with_rp, yaw, lo, hi);
  sat = sat || s < 1.0 || y < 1.0;
  if (saturated != nullptr) *saturated = sat;
  return (with_rp + y * yaw).cwiseMax(lo).cwiseMin(hi);
}

LowLevelOutput LowLevelController::update(const VehicleState& seen, const Eigen::Vector3d& velocity_setpoint,
                                          double yaw, const Eigen::Vector3d& acceleration_ff) {
  LowLevelOutput out;
  const double g = vehicle_.gravity, m = vehicle_.mass;
  const double lim = gains_.max_velocity_setpoint;
  Eigen::Vector3d v_sp = finite(velocity_setpoint) ? velocity_setpoint : Eigen::Vector3d::Zero();
  v_sp = v_sp.cwiseMax(-lim).cwiseMin(lim);
  const Eigen::Vector3d velocity = finite(seen.velocity) ? seen.velocity : Eigen::Vector3d::Zero();

  // Velocity loop (PI + drag feedforward):
  //   a_des = K_v e + K_i int sat_b(e) dt + (c_lin + c_quad |v_sp|) v_sp / m,   e = v_sp - v.
  // The feedforward cancels the still-air drag at the setpoint; the integral (of the error
  // clipped to +-b, so it does not wind up during large transients) takes wind and model error.
  const Eigen::Vector3d e_v = v_sp - velocity;
  const double band = gains_.integral_error_band;
  integral_ += gains_.velocity_integral_gain * dt_ * e_v.cwiseMax(-band).cwiseMin(band);
  integral_ = integral_.cwiseMax(-gains_.integral_limit).cwiseMin(gains_.integral_limit);
  const Eigen::Vector3d drag_ff = (vehicle_.linear_drag + vehicle_.quadratic_drag * v_sp.norm()) / m * v_sp;
  Eigen::Vector3d a = gains_.velocity_gain * e_v + integral_ + drag_ff;
  if (finite(acceleration_ff)) a += acceleration_ff;  // the shaped command's slope (command_ramp_time)

  // Saturations: climb / sink, then tilt (|a_xy| <= (g + a_z) tan(max_tilt)).
  bool sat = false;
  const double az = std::clamp(a.z(), -gains_.max_sink_acceleration, gains_.max_climb_acceleration);
  sat = sat || az != a.z();
  a.z() = az;
  const double a_xy_max = (g + az) * std::tan(gains_.max_tilt);
  const double a_xy = std::hypot(a.x(), a.y());
  if (a_xy > a_xy_max) {
    a.x() *= a_xy_max / a_xy;
    a.y() *= a_xy_max / a_xy;
    sat = true;
  }
  out.acceleration = a;

  // Thrust vector F = m (a + g e3); collective = F . b3 (Lee et al. 2010, Eq. 13), bounded.
  const Eigen::Vector3d force = m * (a + Eigen::Vector3d(0.0, 0.0, g));
  const Eigen::Matrix3d r = seen.rotation.allFinite() ? seen.rotation : Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d r_d = desired_rotation(force, std::isfinite(yaw) ? yaw : 0.0);
  const double t_max = gains_.thrust_headroom * 4.0 * vehicle_.rotor_thrust_max;
  const double t_min = 4.0 * vehicle_.rotor_thrust_min;
  const double thrust_raw = force.dot(r.col(2));
  const double thrust = std::clamp(thrust_raw, t_min, t_max);
  sat = sat || thrust != thrust_raw;
  out.collective_thrust = thrust;

  // Attitude (Lee et al. 2010, Eq. 14 with Omega_d = 0): M = -k_R e_R - k_W e_W + W x J W.
  const Eigen::Vector3d w = finite(seen.body_rate) ? seen.body_rate : Eigen::Vector3d::Zero();
  const Eigen::Vector3d e_r = attitude_error(r, r_d);
  const Eigen::Vector3d torque =
      -k_r_.cwiseProduct(e_r) - k_w_.cwiseProduct(w) + w.cross(vehicle_.inertia.cwiseProduct(w));
  out.torque = torque;
  bool mix_sat = false;
  out.rotor_thrusts = mix(thrust, torque, &mix_sat);
  out.saturated = sat || mix_sat;
  return out;
}

}  // namespace fmpc::dyn
