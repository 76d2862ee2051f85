#include "fmpc/dyn/rigid_body_swarm.hpp"

#include "fmpc/dyn/mujoco_error.hpp"

#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>

namespace fmpc::dyn {
namespace {

int steps_in(double period, double dt) {
  const double k = std::round(period / dt);
  if (!(k >= 1.0) || std::abs(period - k * dt) > 1e-9 * period || k > 1e9) return -1;
  return static_cast<int>(k);
}

int name_id(const mjModel* m, int type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw MujocoError("model has no element named " + name);
  return id;
}

const SwarmSettings& checked(const SwarmSettings& settings, int count) {
  if (count <= 0) throw std::invalid_argument("RigidBodySwarm: count " + std::to_string(count) + " must be positive");
  settings.validate();
  return settings;
}

}  // namespace

const char* to_string(StepStatus status) {
  switch (status) {
    case StepStatus::kOk: return "ok";
    case StepStatus::kInvalidPeriod: return "invalid_period";
    case StepStatus::kInvalidCommand: return "invalid_command";
    case StepStatus::kDiverged: return "diverged";
    case StepStatus::kPhysicsError: return "physics_error";
  }
  return "unknown";
}

RigidBodySwarm::RigidBodySwarm(int count, const SwarmSettings& settings)
    : count_(count),
      settings_(checked(settings, count)),
      // One single-vehicle model, one mjData per vehicle: the vehicles do not touch (no contacts),
      // and MuJoCo 2.2.2's dense actuator moment (nu x nv) would make one N-vehicle model O(N^2).
      mujoco_(swarm_mjcf(settings.vehicle, 1, settings.physics_dt, settings.rk4), count) {
  control_every_ = steps_in(settings.control_dt, settings.physics_dt);
  reference_every_ = steps_in(settings.reference_period, settings.physics_dt);
  const mjModel* m = mujoco_.model();
  const int offset = m->nu - m->na;  // stateful actuators come last; all of ours are stateful
  body_id_ = name_id(m, mjOBJ_BODY, "quad0");
  const int joint = name_id(m, mjOBJ_JOINT, "quad0_joint");
  qpos_adr_ = m->jnt_qposadr[joint];
  qvel_adr_ = m->jnt_dofadr[joint];
  ctrl_adr_ = name_id(m, mjOBJ_ACTUATOR, "quad0_rotor0");
  act_adr_ = ctrl_adr_ - offset;
  for (int i = 0; i < count; ++i) controllers_.emplace_back(settings.vehicle, settings.gains, settings.control_dt);
  hold_.assign(static_cast<std::size_t>(count), false);
  positions_.setZero(3, count);
  velocities_.setZero(3, count);
  position_refs_.setZero(3, count);
  hold_positions_.setZero(3, count);
  commands_.setZero(3, count);
  previous_commands_.setZero(3, count);
  signal_.setZero(3, count);
  slope_.setZero(3, count);
  attitudes_.setZero(4, count);
  rotor_thrusts_.setZero(4, count);
  Eigen::Matrix3Xd start(3, count);
  for (int i = 0; i < count; ++i) start.col(i) = Eigen::Vector3d(1.0 * i, 0.0, 1.0);
  reset(start);
}

RigidBodySwarm::~RigidBodySwarm() = default;

void RigidBodySwarm::reset(const Eigen::Matrix3Xd& positions) {
  Eigen::Matrix4Xd level = Eigen::Matrix4Xd::Zero(4, count_);
  level.row(0).setOnes();
  reset(positions, level);
}

void RigidBodySwarm::reset(const Eigen::Matrix3Xd& positions, const Eigen::Matrix4Xd& attitudes) {
  if (positions.cols() != count_ || !positions.allFinite())
    throw std::invalid_argument("RigidBodySwarm::reset: positions must be finite, 3 x " + std::to_string(count_));
  if (attitudes.cols() != count_ || !attitudes.allFinite() || (attitudes.colwise().norm().array() < 0.5).any())
    throw std::invalid_argument("RigidBodySwarm::reset: attitudes must be finite unit quaternions, 4 x " +
                                std::to_string(count_));
  const mjModel* m = mujoco_.model();
  const double hover = settings_.vehicle.hover_thrust();
  for (int i = 0; i < count_; ++i) {
    mjData* d = mujoco_.data(i);
    mj_resetData(m, d);
    double* q = d->qpos + qpos_adr_;
    q[0] = positions(0, i), q[1] = positions(1, i), q[2] = positions(2, i);
    const Eigen::Vector4d a = attitudes.col(i).normalized();
    q[3] = a[0], q[4] = a[1], q[5] = a[2], q[6] = a[3];
    for (int r = 0; r < 4; ++r) {
      d->act[act_adr_ + r] = hover;
      d->ctrl[ctrl_adr_ + r] = hover;
    }
    controllers_[static_cast<std::size_t>(i)].reset();
    mujoco_.forward(i);
  }
  step_ = 0;
  time_ = 0.0;
  hold_.assign(hold_.size(), false);
  position_refs_ = positions;
  hold_positions_ = positions;
  commands_.setZero();
  previous_commands_.setZero();
  signal_.setZero();
  slope_.setZero();
  period_start_ = 0;
  gust_.setZero();
  rng_.seed(settings_.disturbances.seed);
  normal_.reset();
  read_state();
}

void RigidBodySwarm::pose_for_rendering(const Eigen::Matrix3Xd& positions, const Eigen::Matrix4Xd& attitudes,
                                        const Eigen::Matrix4Xd& rotor_thrusts) {
  if (positions.cols() != count_ || attitudes.cols() != count_ || rotor_thrusts.cols() != count_)
    throw std::invalid_argument("RigidBodySwarm::pose_for_rendering: expected " + std::to_string(count_) + " columns");
  const mjModel* m = mujoco_.model();
  for (int i = 0; i < count_; ++i) {
    mjData* d = mujoco_.data(i);
    double* q = d->qpos + qpos_adr_;
    const Eigen::Vector4d a = attitudes.col(i).norm() > 0.5 ? Eigen::Vector4d(attitudes.col(i).normalized())
                                                             : Eigen::Vector4d(1, 0, 0, 0);
    for (int k = 0; k < 3; ++k) q[k] = positions(k, i);
    for (int k = 0; k < 4; ++k) q[3 + k] = a[k];
    for (int r = 0; r < 4; ++r) d->act[act_adr_ + r] = rotor_thrusts(r, i);
    mj_kinematics(m, d);
  }
  read_state();
}

void RigidBodySwarm::set_hold(int i, bool hold) {
  if (i < 0 || i >= count_) return;
  hold_[static_cast<std::size_t>(i)] = hold;
  hold_positions_.col(i) = positions_.col(i);
  position_refs_.col(i) = positions_.col(i);
}

void RigidBodySwarm::read_state() {
  for (int i = 0; i < count_; ++i) {
    const mjData* d = mujoco_.data(i);
    const double* q = d->qpos + qpos_adr_;
    const double* v = d->qvel + qvel_adr_;
    positions_.col(i) = Eigen::Vector3d(q[0], q[1], q[2]);
    attitudes_.col(i) = Eigen::Vector4d(q[3], q[4], q[5], q[6]);
    velocities_.col(i) = Eigen::Vector3d(v[0], v[1], v[2]);
    for (int r = 0; r < 4; ++r) rotor_thrusts_(r, i) = d->act[act_adr_ + r];
  }
}

long RigidBodySwarm::bad_state_warnings() const {
  long n = 0;
  for (int i = 0; i < count_; ++i) {
    const mjData* d = mujoco_.data(i);
    n += d->warning[mjWARN_BADQACC].number + d->warning[mjWARN_BADQPOS].number +
         d->warning[mjWARN_BADQVEL].number + d->warning[mjWARN_BADCTRL].number;
  }
  return n;
}

void RigidBodySwarm::apply_drag() {
  // Drag on the relative air velocity: F = -(c_lin + c_quad |v - w|) (v - w), at the centre of mass.
  const Eigen::Vector3d air = settings_.disturbances.wind + gust_;
  const double c1 = settings_.vehicle.linear_drag, c2 = settings_.vehicle.quadratic_drag;
  for (int i = 0; i < count_; ++i) {
    mjData* d = mujoco_.data(i);
    const double* v = d->qvel + qvel_adr_;
    const Eigen::Vector3d rel = Eigen::Vector3d(v[0], v[1], v[2]) - air;
    const Eigen::Vector3d f = -(c1 + c2 * rel.norm()) * rel;
    double* x = d->xfrc_applied + 6 * body_id_;
    x[0] = f.x(), x[1] = f.y(), x[2] = f.z(), x[3] = x[4] = x[5] = 0.0;
  }
}

void RigidBodySwarm::control_update() {
  const Disturbances& dist = settings_.disturbances;
  const double dt = settings_.control_dt;
  // Gusts: first-order Gauss-Markov (Ornstein-Uhlenbeck) per axis, exact discretisation.
  if (dist.gust_stddev > 0.0) {
    const double a = std::exp(-dt / dist.gust_time_constant);
    const double b = dist.gust_stddev * std::sqrt(1.0 - a * a);
    for (int k = 0; k < 3; ++k) gust_[k] = a * gust_[k] + b * normal_(rng_);
  }
  for (int i = 0; i < count_; ++i) {
    const auto iu = static_cast<std::size_t>(i);
    mjData* d = mujoco_.data(i);
    const double* q = d->qpos + qpos_adr_;
    const double* v = d->qvel + qvel_adr_;
    VehicleState seen;
    Eigen::Quaterniond quat(q[3], q[4], q[5], q[6]);
    quat.normalize();
    seen.position = Eigen::Vector3d(q[0], q[1], q[2]);
    seen.velocity = Eigen::Vector3d(v[0], v[1], v[2]);
    seen.body_rate = Eigen::Vector3d(v[3], v[4], v[5]);  // free joint: angular velocity in the body frame
    if (dist.position_noise > 0.0)
      for (int k = 0; k < 3; ++k) seen.position[k] += dist.position_noise * normal_(rng_);
    if (dist.velocity_noise > 0.0)
      for (int k = 0; k < 3; ++k) seen.velocity[k] += dist.velocity_noise * normal_(rng_);
    if (dist.attitude_noise > 0.0) {
      Eigen::Vector3d rv;
      for (int k = 0; k < 3; ++k) rv[k] = dist.attitude_noise * normal_(rng_);
      const double angle = rv.norm();
      if (angle > 0.0) quat = quat * Eigen::Quaterniond(Eigen::AngleAxisd(angle, rv / angle));
    }
    seen.rotation = quat.toRotationMatrix();

    LowLevelController& c = controllers_[iu];
    Eigen::Vector3d v_sp;
    Eigen::Vector3d a_ff = Eigen::Vector3d::Zero();
    if (hold_[iu]) {
      v_sp = c.position_loop(seen, hold_positions_.col(i), Eigen::Vector3d::Zero());
    } else if (settings_.feed == FeedMode::kPosition) {
      const Eigen::Vector3d ff = settings_.position_feedforward ? Eigen::Vector3d(signal_.col(i)) : Eigen::Vector3d::Zero();
      v_sp = c.position_loop(seen, position_refs_.col(i), ff);
      if (settings_.position_feedforward) a_ff = slope_.col(i);
    } else {
      v_sp = signal_.col(i);
      a_ff = slope_.col(i);
    }
    const LowLevelOutput out = c.update(seen, v_sp, 0.0, a_ff);
    if (out.saturated) ++saturated_;
    for (int r = 0; r < 4; ++r) d->ctrl[ctrl_adr_ + r] = out.rotor_thrusts[r];
  }
}

void RigidBodySwarm::shape_commands() {
  // command_ramp_time tau > 0: w(t) = u_prev + min(1, (t - t_k) / tau) (u - u_prev), slope
  // (u - u_prev) / tau while ramping (acceleration feed-forward); tau = 0: w = u, no slope.
  const double tau = settings_.command_ramp_time;
  if (!(tau > 0.0)) {
    signal_ = commands_;
    slope_.setZero();
    return;
  }
  const double elapsed = static_cast<double>(step_ - period_start_) * settings_.physics_dt;
  if (elapsed >= tau) {
    signal_ = commands_;
    slope_.setZero();
  } else {
    signal_ = previous_commands_ + (elapsed / tau) * (commands_ - previous_commands_);
    slope_ = (commands_ - previous_commands_) / tau;
  }
}

StepResult RigidBodySwarm::advance(const Eigen::Ref<const Eigen::Matrix3Xd>& velocity_commands, double period) {
  StepResult result;
  const int steps = steps_in(period, settings_.physics_dt);
  if (steps < 0) {
    result.status = StepStatus::kInvalidPeriod;
    return result;
  }
  if (velocity_commands.cols() != count_) {
    result.status = StepStatus::kInvalidCommand;
    return result;
  }
  // The new ramp starts where the shaped signal is now (the previous command once its ramp ended).
  shape_commands();
  previous_commands_ = signal_;
  period_start_ = step_;
  for (int i = 0; i < count_; ++i)
    for (int k = 0; k < 3; ++k) {
      const double u = velocity_commands(k, i);
      if (std::isfinite(u)) {
        commands_(k, i) = u;
      } else {
        commands_(k, i) = 0.0;
        ++result.nonfinite_commands;
      }
    }
  if (settings_.feed == FeedMode::kPosition && settings_.reference_from_measured)
    for (int i = 0; i < count_; ++i)
      if (!hold_[static_cast<std::size_t>(i)]) position_refs_.col(i) = positions_.col(i);
  const mjModel* m = mujoco_.model();
  saturated_ = 0;
  const long bad_before = bad_state_warnings();
  try {
    for (int s = 0; s < steps; ++s) {
      shape_commands();
      if (settings_.feed == FeedMode::kPosition && step_ % reference_every_ == 0)
        position_refs_ += settings_.reference_period * signal_;  // Euler at T_r (Sec. 4.2); signal_ = commands_ unshaped
      if (step_ % control_every_ == 0) control_update();
      apply_drag();
      for (int i = 0; i < count_; ++i) mj_step(m, mujoco_.data(i));
      ++step_;
    }
  } catch (...) {
    result.status = StepStatus::kPhysicsError;
  }
  time_ = static_cast<double>(step_) * settings_.physics_dt;
  if (result.status == StepStatus::kOk && bad_state_warnings() != bad_before) result.status = StepStatus::kDiverged;
  read_state();
  if (!positions_.allFinite() || !attitudes_.allFinite()) {
    result.status = StepStatus::kPhysicsError;
    positions_ = positions_.unaryExpr([](double x) { return std::isfinite(x) ? x : 0.0; });
    attitudes_ = attitudes_.unaryExpr([](double x) { return std::isfinite(x) ? x : 0.0; });
  }
  result.saturated_updates = saturated_;
  return result;
}

}  // namespace fmpc::dyn
