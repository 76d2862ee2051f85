#include <fmpc/net/mission_command.hpp>

#include <fmpc/mpc/obstacle.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace fmpc::net {

namespace {
Eigen::Vector3d point(const MissionCommandMsg& c, int k) { return {c.points[k].x, c.points[k].y, c.points[k].z}; }
}  // namespace

void to_dds(const sim::MissionEvent& e, double at, MissionCommandMsg& out) {
  const bool formation = e.kind == sim::MissionEvent::Kind::kFormation;
  const auto& list = formation ? e.formation : e.points;
  if (list.size() > static_cast<size_t>(kMaxMissionPoints))
    throw std::invalid_argument(std::to_string(list.size()) + " points: a mission command holds at most " +
                                std::to_string(kMaxMissionPoints));
  out = MissionCommandMsg{};
  out.at = at;
  out.kind = static_cast<std::uint8_t>(e.kind);
  out.assign = formation ? static_cast<std::uint8_t>(e.assign) : 0;
  out.point_count = static_cast<std::int32_t>(list.size());
  for (size_t k = 0; k < list.size(); ++k) out.points[k] = {list[k].x(), list[k].y(), list[k].z()};
}

sim::MissionEvent from_dds(const MissionCommandMsg& c, double at) {
  sim::MissionEvent e;
  e.at = at;
  e.kind = static_cast<sim::MissionEvent::Kind>(c.kind);
  e.assign = static_cast<sim::MissionEvent::Assign>(c.assign);
  const int count = std::clamp<int>(c.point_count, 0, kMaxMissionPoints);
  auto& list = e.kind == sim::MissionEvent::Kind::kFormation ? e.formation : e.points;
  for (int k = 0; k < count; ++k) list.push_back(point(c, k));
  return e;
}

MissionLimits mission_limits(const sim::Scenario& sc, const MessageBounds& bounds) {
  MissionLimits l;
  l.agents = sc.size();
  l.has_leader = sc.mission.enabled && sc.mission.has_leader;
  l.safety_distance = sc.controller.collision.safety_distance;
  l.planar = sc.planar();
  l.lo = bounds.lo.array() + kMissionInset;
  l.hi = bounds.hi.array() - kMissionInset;
  return l;
}

Verdict judge(const MissionCommandMsg& c, const MissionLimits& l, const sim::Mission& mission) {
  if (c.kind > 2 || c.assign > 1 || (c.assign != 0 && c.kind != 2)) return Verdict::kMalformed;
  const bool formation = c.kind == 2;
  if (c.point_count < 1 || c.point_count > kMaxMissionPoints || (c.kind == 0 && c.point_count != 1) ||
      (formation && c.point_count != l.agents))
    return Verdict::kMalformed;
  if (!std::isfinite(c.at)) return Verdict::kNonFinite;
  for (int k = 0; k < c.point_count; ++k)
    if (!point(c, k).allFinite()) return Verdict::kNonFinite;
  if (!formation && !l.has_leader) return Verdict::kMalformed;  // no leader to move
  auto inside = [&](const Eigen::Vector3d& p) { return (p.array() >= l.lo.array()).all() && (p.array() <= l.hi.array()).all(); };
  if (!formation) {
    for (int k = 0; k < c.point_count; ++k)
      for (const Eigen::Vector3d& d : mission.displacements())
        if (!inside(point(c, k) + d)) return Verdict::kOutOfBounds;
    return Verdict::kAccepted;
  }
  for (int a = 0; a < c.point_count; ++a)
    for (int b = a + 1; b < c.point_count; ++b)
      if (plane_distance(point(c, a), point(c, b), l.planar) < l.safety_distance) return Verdict::kMalformed;
  if (l.has_leader) {
    for (int k = 0; k < c.point_count; ++k)
      if (!inside(mission.hold() + point(c, k))) return Verdict::kOutOfBounds;
    return Verdict::kAccepted;
  }
  // Without a leader the formation forms where consensus puts it: it must at least fit.
  Eigen::Vector3d lo = point(c, 0), hi = point(c, 0);
  for (int k = 1; k < c.point_count; ++k) {
    lo = lo.cwiseMin(point(c, k));
    hi = hi.cwiseMax(point(c, k));
  }
  return ((hi - lo).array() <= (l.hi - l.lo).array()).all() ? Verdict::kAccepted : Verdict::kOutOfBounds;
}

MissionFollower::MissionFollower(const Participant& participant, const sim::Scenario& scenario, const MessageBounds& bounds,
                                 double quarantine_s)
    : reader_(participant, mission_topic(), kMissionReaderQos),
      limits_(mission_limits(scenario, bounds)),
      quarantine_ns_(static_cast<std::int64_t>(std::min(quarantine_s, 1e9) * 1e9)) {
  pending_.reserve(16);
}

}  // namespace fmpc::net
