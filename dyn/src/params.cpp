#include "fmpc/dyn/params.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace fmpc::dyn {
namespace {

[[noreturn]] void fail(const std::string& field, double value, const std::string& rule) {
  std::ostringstream s;
  s << field << ": " << value << " " << rule;
  throw std::invalid_argument(s.str());
}
void positive(const std::string& field, double v) {
  if (!std::isfinite(v) || v <= 0.0) fail(field, v, "must be positive and finite");
}
void non_negative(const std::string& field, double v) {
  if (!std::isfinite(v) || v < 0.0) fail(field, v, "must be non-negative and finite");
}
bool multiple_of(double period, double dt) {
  const double k = std::round(period / dt);
  return k >= 1.0 && std::abs(period - k * dt) <= 1e-9 * period;
}

}  // namespace

void VehicleParams::validate() const {
  positive("vehicle.mass", mass);
  positive("vehicle.inertia[0]", inertia.x());
  positive("vehicle.inertia[1]", inertia.y());
  positive("vehicle.inertia[2]", inertia.z());
  // Principal moments of a rigid body obey the triangle inequality.
  if (inertia.x() + inertia.y() < inertia.z() || inertia.y() + inertia.z() < inertia.x() ||
      inertia.x() + inertia.z() < inertia.y())
    fail("vehicle.inertia[2]", inertia.z(), "violates the triangle inequality of principal moments");
  positive("vehicle.arm_x", arm_x);
  positive("vehicle.arm_y", arm_y);
  non_negative("vehicle.rotor_thrust_min", rotor_thrust_min);
  positive("vehicle.rotor_thrust_max", rotor_thrust_max);
  if (rotor_thrust_max <= rotor_thrust_min)
    fail("vehicle.rotor_thrust_max", rotor_thrust_max, "must exceed vehicle.rotor_thrust_min");
  if (4.0 * rotor_thrust_max <= mass * gravity)
    fail("vehicle.rotor_thrust_max", rotor_thrust_max,
         "cannot lift the vehicle (4 f_max must exceed m g = " + std::to_string(mass * gravity) + " N)");
  if (4.0 * rotor_thrust_min >= mass * gravity)
    fail("vehicle.rotor_thrust_min", rotor_thrust_min, "does not let the vehicle descend");
  positive("vehicle.motor_time_constant", motor_time_constant);
  positive("vehicle.yaw_moment_coefficient", yaw_moment_coefficient);
  non_negative("vehicle.linear_drag", linear_drag);
  non_negative("vehicle.quadratic_drag", quadratic_drag);
  positive("vehicle.gravity", gravity);
}

void LowLevelGains::validate() const {
  non_negative("gains.position_gain", position_gain);
  positive("gains.velocity_gain", velocity_gain);
  non_negative("gains.velocity_integral_gain", velocity_integral_gain);
  non_negative("gains.integral_limit", integral_limit);
  positive("gains.integral_error_band", integral_error_band);
  positive("gains.max_velocity_setpoint", max_velocity_setpoint);
  if (!(max_tilt > 0.0 && max_tilt < 1.5)) fail("gains.max_tilt", max_tilt, "must be in (0, 1.5) rad");
  positive("gains.max_climb_acceleration", max_climb_acceleration);
  positive("gains.max_sink_acceleration", max_sink_acceleration);
  positive("gains.attitude_frequency", attitude_frequency);
  positive("gains.attitude_damping", attitude_damping);
  positive("gains.yaw_frequency", yaw_frequency);
  positive("gains.yaw_damping", yaw_damping);
  if (!(thrust_headroom > 0.0 && thrust_headroom <= 1.0))
    fail("gains.thrust_headroom", thrust_headroom, "must be in (0, 1]");
}

void Disturbances::validate() const {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(wind[i])) fail("disturbances.wind[" + std::to_string(i) + "]", wind[i], "must be finite");
  non_negative("disturbances.gust_stddev", gust_stddev);
  positive("disturbances.gust_time_constant", gust_time_constant);
  non_negative("disturbances.position_noise", position_noise);
  non_negative("disturbances.velocity_noise", velocity_noise);
  non_negative("disturbances.attitude_noise", attitude_noise);
}

void SwarmSettings::validate() const {
  vehicle.validate();
  gains.validate();
  disturbances.validate();
  positive("physics_dt", physics_dt);
  if (!std::isfinite(command_ramp_time) || command_ramp_time < 0.0)
    fail("command_ramp_time", command_ramp_time, "must be finite and not negative");
  positive("control_dt", control_dt);
  positive("reference_period", reference_period);
  if (physics_dt > 0.01) fail("physics_dt", physics_dt, "must be at most 0.01 s");
  if (!multiple_of(control_dt, physics_dt))
    fail("control_dt", control_dt, "must be a multiple of physics_dt (" + std::to_string(physics_dt) + ")");
  if (!multiple_of(reference_period, physics_dt))
    fail("reference_period", reference_period,
         "must be a multiple of physics_dt (" + std::to_string(physics_dt) + ")");
  // Euler integration of the filter actuator is stable (and keeps act within the ctrl range,
  // as a convex combination) only for dt < tau.
  if (physics_dt >= vehicle.motor_time_constant)
    fail("physics_dt", physics_dt,
         "must be smaller than vehicle.motor_time_constant (" + std::to_string(vehicle.motor_time_constant) + ")");
}

}  // namespace fmpc::dyn
