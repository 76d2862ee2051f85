// The rigid-body plant over dyn::RigidBodySwarm and the parsing of its dynamics keys.
#include <fmpc/sim/mujoco_plant.hpp>

#include "yaml_read.hpp"

#include <fmpc/sim/metrics.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace fmpc::sim {
namespace {

using detail::Reader;

void read_number(const Reader& r, const YAML::Node& map, const std::string& path, const char* key, double& out) {
  if (const YAML::Node n = map[key]) out = r.number(n, Reader::key(path, key));
}

struct NumberKey {
  const char* key;
  double* out;
};

// One mapping of numbers: its known keys are the numbers' and `others` (read by the caller), so
// the list of keys and the reading cannot drift apart.
void read_numbers(const Reader& r, const YAML::Node& map, const std::string& path, std::initializer_list<NumberKey> numbers,
                  std::initializer_list<const char*> others = {}) {
  std::vector<std::string> known(others.begin(), others.end());
  for (const NumberKey& k : numbers) known.emplace_back(k.key);
  r.keys(map, path, known);
  for (const NumberKey& k : numbers) read_number(r, map, path, k.key, *k.out);
}

}  // namespace

dyn::SwarmSettings mujoco_settings(const Scenario& sc) {
  const Reader r(sc.source.empty() ? std::string("scenario") : sc.source);
  dyn::SwarmSettings s;
  s.disturbances.seed = sc.seed;
  if (sc.dynamics.options_yaml.empty()) return s;
  YAML::Node root;
  try {
    root = YAML::Load(sc.dynamics.options_yaml);
  } catch (const YAML::Exception& e) {
    r.fail("dynamics", std::string("not YAML: ") + e.what());
  }
  read_numbers(r, root, "dynamics",
               {{"command_ramp_time", &s.command_ramp_time},
                {"physics_dt", &s.physics_dt},
                {"control_dt", &s.control_dt},
                {"reference_period", &s.reference_period}},
               {"feed", "position_feedforward", "reference_from_measured", "integrator", "vehicle", "gains", "disturbances"});
  if (const YAML::Node n = root["feed"])
    s.feed = r.choice(n, "dynamics.feed", {"velocity", "position"}) == "position" ? dyn::FeedMode::kPosition
                                                                                  : dyn::FeedMode::kVelocity;
  if (const YAML::Node n = root["position_feedforward"]) s.position_feedforward = r.boolean(n, "dynamics.position_feedforward");
  if (const YAML::Node n = root["reference_from_measured"])
    s.reference_from_measured = r.boolean(n, "dynamics.reference_from_measured");
  if (const YAML::Node n = root["integrator"]) s.rk4 = r.choice(n, "dynamics.integrator", {"euler", "rk4"}) == "rk4";
  if (const YAML::Node v = root["vehicle"]) {
    auto& x = s.vehicle;
    read_numbers(r, v, "dynamics.vehicle",
                 {{"mass", &x.mass},
                  {"arm_x", &x.arm_x},
                  {"arm_y", &x.arm_y},
                  {"rotor_thrust_min", &x.rotor_thrust_min},
                  {"rotor_thrust_max", &x.rotor_thrust_max},
                  {"motor_time_constant", &x.motor_time_constant},
                  {"yaw_moment_coefficient", &x.yaw_moment_coefficient},
                  {"linear_drag", &x.linear_drag},
                  {"quadratic_drag", &x.quadratic_drag}},
                 {"inertia"});
    if (const YAML::Node n = v["inertia"]) x.inertia = r.vec3(n, "dynamics.vehicle.inertia");
  }
  if (const YAML::Node g = root["gains"]) {
    auto& x = s.gains;
    read_numbers(r, g, "dynamics.gains",
                 {{"position_gain", &x.position_gain},
                  {"velocity_gain", &x.velocity_gain},
                  {"velocity_integral_gain", &x.velocity_integral_gain},
                  {"integral_limit", &x.integral_limit},
                  {"integral_error_band", &x.integral_error_band},
                  {"max_velocity_setpoint", &x.max_velocity_setpoint},
                  {"max_tilt", &x.max_tilt},
                  {"max_climb_acceleration", &x.max_climb_acceleration},
                  {"max_sink_acceleration", &x.max_sink_acceleration},
                  {"attitude_frequency", &x.attitude_frequency},
                  {"attitude_damping", &x.attitude_damping},
                  {"yaw_frequency", &x.yaw_frequency},
                  {"yaw_damping", &x.yaw_damping},
                  {"thrust_headroom", &x.thrust_headroom}});
  }
  if (const YAML::Node d = root["disturbances"]) {
    const std::string q = "dynamics.disturbances";
    auto& x = s.disturbances;
    read_numbers(r, d, q,
                 {{"gust_stddev", &x.gust_stddev},
                  {"gust_time_constant", &x.gust_time_constant},
                  {"position_noise", &x.position_noise},
                  {"velocity_noise", &x.velocity_noise},
                  {"attitude_noise", &x.attitude_noise}},
                 {"wind", "seed"});
    if (const YAML::Node n = d["wind"]) x.wind = r.vec3(n, q + ".wind");
    if (const YAML::Node n = d["seed"]) x.seed = static_cast<std::uint64_t>(r.integer(n, q + ".seed", 0, 1LL << 62));
  }
  try {
    s.validate();  // messages name the field as in the YAML: "vehicle.mass: -1 must be positive ..."
  } catch (const std::invalid_argument& e) {
    r.fail("", std::string("dynamics.") + e.what());
  }
  const double k = std::round(sc.dt / s.physics_dt);
  if (k < 1.0 || std::abs(sc.dt - k * s.physics_dt) > 1e-9 * sc.dt)
    r.fail("dynamics.physics_dt", detail::format_number(s.physics_dt) + " must divide dt (" + detail::format_number(sc.dt) + ")");
  return s;
}

MujocoPlant::MujocoPlant(const Scenario& sc)
    : swarm_(sc.size() > 0 ? sc.size() : 1, mujoco_settings(sc)),
      dt_(sc.dt) {
  for (const auto& a : sc.agents) controlled_.push_back(a.controlled);
  const int n = static_cast<int>(controlled_.size());
  positions_.assign(static_cast<std::size_t>(n), Eigen::Vector3d::Zero());
  commands_.setZero(3, n);
  capacity_ = sc.steps() + 1;
  log_.setZero(14, static_cast<Eigen::Index>(capacity_) * n);
  wind_log_.setZero(3, capacity_);
  saturated_log_.assign(static_cast<std::size_t>(capacity_), 0);
  status_counts_.assign(5, 0);
}

void MujocoPlant::record() {
  const int n = swarm_.size();
  for (int i = 0; i < n; ++i) positions_[static_cast<std::size_t>(i)] = swarm_.positions().col(i);
  if (records_ >= capacity_) return;  // longer than the scenario: positions only, no allocation
  for (int i = 0; i < n; ++i) {
    auto c = log_.col(static_cast<Eigen::Index>(records_) * n + i);
    c.segment<3>(0) = swarm_.positions().col(i);
    c.segment<4>(3) = swarm_.attitudes().col(i);
    c.segment<4>(7) = swarm_.rotor_thrusts().col(i);
    c.segment<3>(11) = swarm_.velocities().col(i);
  }
  wind_log_.col(records_) = swarm_.wind();
  ++records_;
}

void MujocoPlant::reset(std::span<const Eigen::Vector3d> x0) {
  Eigen::Matrix3Xd p(3, swarm_.size());
  for (int i = 0; i < swarm_.size(); ++i) p.col(i) = x0[static_cast<std::size_t>(i)];
  swarm_.reset(p);
  for (int i = 0; i < swarm_.size(); ++i)
    if (!controlled_[static_cast<std::size_t>(i)]) swarm_.set_hold(i, true);
  records_ = 0;
  status_counts_.assign(5, 0);
  record();
}

void MujocoPlant::advance(std::span<const Eigen::Vector3d> commands, double dt) {
  for (int i = 0; i < swarm_.size(); ++i) commands_.col(i) = commands[static_cast<std::size_t>(i)];
  const dyn::StepResult res = swarm_.advance(commands_, dt);
  ++status_counts_[static_cast<std::size_t>(res.status)];
  if (records_ < capacity_) saturated_log_[static_cast<std::size_t>(records_)] = res.saturated_updates;
  record();
}

void MujocoPlant::recorded(int r, Eigen::Matrix3Xd& position, Eigen::Matrix4Xd& attitude, Eigen::Matrix4Xd& thrust) const {
  const int n = swarm_.size();
  position.resize(3, n);
  attitude.resize(4, n);
  thrust.resize(4, n);
  for (int i = 0; i < n; ++i) {
    const auto c = log_.col(static_cast<Eigen::Index>(r) * n + i);
    position.col(i) = c.segment<3>(0);
    attitude.col(i) = c.segment<4>(3);
    thrust.col(i) = c.segment<4>(7);
  }
}

void MujocoPlant::write_outputs(const std::string& dir) const {
  std::ostringstream o;
  o << "step,t,agent,qw,qx,qy,qz,roll_deg,pitch_deg,tilt_deg,f0,f1,f2,f3,vx,vy,vz,wind_x,wind_y,wind_z,saturated\n";
  const int n = swarm_.size();
  char line[512];
  for (int r = 0; r < records_; ++r)
    for (int i = 0; i < n; ++i) {
      const auto c = log_.col(static_cast<Eigen::Index>(r) * n + i);
      const double w = c[3], x = c[4], y = c[5], z = c[6];
      const double roll = std::atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * 180.0 / M_PI;
      const double pitch = std::asin(std::clamp(2 * (w * y - z * x), -1.0, 1.0)) * 180.0 / M_PI;
      const double tilt = std::acos(std::clamp(1 - 2 * (x * x + y * y), -1.0, 1.0)) * 180.0 / M_PI;
      std::snprintf(line, sizeof line,
                    "%d,%.3f,%d,%.6f,%.6f,%.6f,%.6f,%.3f,%.3f,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.3f,%d\n", r,
                    r * dt_, i, w, x, y, z, roll, pitch, tilt, c[7], c[8], c[9], c[10], c[11], c[12], c[13],
                    wind_log_(0, r), wind_log_(1, r), wind_log_(2, r), saturated_log_[static_cast<std::size_t>(r)]);
      o << line;
    }
  write_file_atomic(dir + "/vehicles.csv", o.str());
}

}  // namespace fmpc::sim
