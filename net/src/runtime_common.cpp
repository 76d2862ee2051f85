#include "runtime_common.hpp"

#include "signals.hpp"

#include <sys/resource.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace fmpc::net {

const char* to_string(TimingMode m) { return m == TimingMode::kLockstep ? "lockstep" : "realtime"; }

TimingMode parse_mode(const std::string& s) {
  if (s == "lockstep") return TimingMode::kLockstep;
  if (s == "realtime") return TimingMode::kRealtime;
  throw std::invalid_argument("--mode: '" + s + "' must be lockstep or realtime");
}

void RuntimeOptions::validate() const {
  dds.validate();
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string(name) + ": " + std::to_string(v) + " must be positive");
  };
  positive(speed, "--speed");
  if (!(drop >= 0.0 && drop < 1.0)) throw std::invalid_argument("--drop: " + std::to_string(drop) + " must be in [0, 1)");
  if (!(delay >= 0.0 && delay < 60.0)) throw std::invalid_argument("--delay: " + std::to_string(delay * 1e3) + " ms must be in [0, 60000)");
  positive(stale_after, "--stale-after");
  positive(lost_after, "--lost-after");
  if (!(lost_after > stale_after))
    throw std::invalid_argument("--lost-after: " + std::to_string(lost_after) + " must exceed --stale-after (" +
                                std::to_string(stale_after) + ")");
  if (!(lost_inflation >= 0.0)) throw std::invalid_argument("--lost-inflation: must be >= 0");
  positive(cmd_timeout, "--cmd-timeout");
  positive(step_timeout, "--step-timeout");
  positive(start_timeout, "--start-timeout");
  if (!(envelope_margin >= 0.0 && envelope_margin < 1e6))
    throw std::invalid_argument("--envelope-margin: " + std::to_string(envelope_margin) + " must be in [0, 1e6) m");
  if (!(quarantine >= 0.0 && quarantine <= 3600.0))
    throw std::invalid_argument("--quarantine: " + std::to_string(quarantine) + " must be in [0, 3600] s");
  if (neighbour_positions != "mocap" && neighbour_positions != "message")
    throw std::invalid_argument("--neighbour-positions: '" + neighbour_positions + "' must be mocap or message");
  if (duration == 0.0 || std::isnan(duration)) throw std::invalid_argument("--duration: must be positive");
}

Node::Node(const DdsOptions& options) {
  detail::install_stop_handler();
  participant_ = std::make_unique<Participant>(options);
  guard_ = GuardCondition(*participant_);
  detail::set_stop_guard(guard_.get());
  ws_ = WaitSet(*participant_);
  ws_.attach(guard_.get());
}

Node::~Node() { detail::set_stop_guard(0); }

void enable_matched_status(dds_entity_t e, bool writer) {
  dds_set_status_mask(e, writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS);
}

namespace {
constexpr double kWorkspaceMargin = 1.0;  //!< [m] around a scenario's workspace box (noise, rigid-body overshoot)
}  // namespace

MessageBounds bounds_of(const sim::Scenario& sc, const RuntimeOptions& o) {
  MessageBounds b;
  b.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  b.hi = -b.lo;
  for (const auto& a : sc.agents) {
    b.lo = b.lo.cwiseMin(a.position);
    b.hi = b.hi.cwiseMax(a.position);
    for (const auto& c : sc.agents) {
      const Eigen::Vector3d settle = c.position - c.displacement + a.displacement;
      b.lo = b.lo.cwiseMin(settle);
      b.hi = b.hi.cwiseMax(settle);
    }
  }
  if (sc.mission.enabled) {
    // Issue 14: and every place the mission takes the formation, each leader point (its start,
    // the goals, the waypoints) with each displacement of any formation it has (a live command
    // stays inside: mission_command.hpp).
    std::vector<Eigen::Vector3d> points, displacements;
    if (sc.mission.has_leader) points.push_back(sc.mission.leader.position);
    else  // without a leader the formations settle about the virtual agents' start
      for (const auto& a : sc.agents) points.push_back(a.position - a.displacement);
    for (const auto& a : sc.agents) displacements.push_back(a.displacement);
    for (const auto& e : sc.mission.events) {
      points.insert(points.end(), e.points.begin(), e.points.end());
      displacements.insert(displacements.end(), e.formation.begin(), e.formation.end());
    }
    for (const auto& p : points)
      for (const auto& d : displacements) {
        b.lo = b.lo.cwiseMin(p + d);
        b.hi = b.hi.cwiseMax(p + d);
      }
  }
  b.lo.array() -= o.envelope_margin;
  b.hi.array() += o.envelope_margin;
  if (const auto& w = sc.controller.workspace; w.enabled) {  // the controller keeps them inside it
    b.lo = w.min.array() - kWorkspaceMargin;
    b.hi = w.max.array() + kWorkspaceMargin;
  }
  const Eigen::Vector3d& vmin = sc.controller.velocity_min;
  const Eigen::Vector3d& vmax = sc.controller.velocity_max;
  b.v_min = vmin - 1e-6 * vmin.cwiseAbs().cwiseMax(1.0);
  b.v_max = vmax + 1e-6 * vmax.cwiseAbs().cwiseMax(1.0);
  b.max_speed = 1.5 * vmin.cwiseAbs().cwiseMax(vmax.cwiseAbs()).norm();
  b.jump_margin = 0.05 + 12.0 * std::sqrt(3.0) * sc.noise.position_stddev;
  b.max_age = o.lost_after + o.delay + 2.0 * sc.dt;
  b.plan_skew = kMaxHorizon * sc.dt;
  return b;
}

DdsOptions in_enclave(DdsOptions o, const std::string& enclave) {
  if (!o.keystore.empty() && o.enclave.empty()) o.enclave = enclave;
  return o;
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void check_supported(const sim::Scenario& sc) {
  if (sc.second_pass)
    throw std::invalid_argument(sc.source + ": controller.second_pass: true is not supported by the DDS runtime");
}

sim::Scenario with_duration(const sim::Scenario& scenario, const RuntimeOptions& options) {
  sim::Scenario s = scenario;
  if (options.duration > 0) s.duration = options.duration;
  return s;
}

}  // namespace fmpc::net
