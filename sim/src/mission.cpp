// The mission as it unfolds (mission.hpp) and the bottleneck assignment of `assign: optimal`.
#include <fmpc/sim/mission.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace fmpc::sim {

namespace {

using Cost = std::int64_t;  //!< [um]

//! Kuhn's augmenting paths: whether the quadcopters can all be matched to slots along the pairs
//! allowed (cost <= limit). match[slot] = quadcopter or -1.
bool perfect_matching(const std::vector<Cost>& c, int n, Cost limit, std::vector<int>& match) {
  match.assign(n, -1);
  std::vector<char> seen(n);
  // Depth-first search for an augmenting path from quadcopter i (depth at most n).
  auto augment = [&](auto&& self, int i) -> bool {
    for (int s = 0; s < n; ++s) {
      if (c[static_cast<size_t>(i) * n + s] > limit || seen[s]) continue;
      seen[s] = 1;
      if (match[s] < 0 || self(self, match[s])) {
        match[s] = i;
        return true;
      }
    }
    return false;
  };
  for (int i = 0; i < n; ++i) {
    std::fill(seen.begin(), seen.end(), 0);
    if (!augment(augment, i)) return false;
  }
  return true;
}

//! The assignment of least total cost (the Hungarian method with row and column potentials,
//! O(n^3)); entries above `limit` are never used (a perfect matching within it exists).
std::vector<int> least_total(const std::vector<Cost>& c, int n, Cost limit) {
  const Cost forbidden = limit * n + 1;  // more than any total within the limit
  auto a = [&](int i, int s) { return c[static_cast<size_t>(i) * n + s] > limit ? forbidden : c[static_cast<size_t>(i) * n + s]; };
  constexpr Cost kInf = std::numeric_limits<Cost>::max() / 4;
  // 1-based: row 0 and column 0 are the method's virtual start.
  std::vector<Cost> u(n + 1, 0), v(n + 1, 0), least(n + 1);
  std::vector<int> owner(n + 1, 0), from(n + 1, 0);  // owner[slot] = row, from[slot] = previous slot on the path
  std::vector<char> used(n + 1);
  for (int row = 1; row <= n; ++row) {
    owner[0] = row;
    int s0 = 0;
    std::fill(least.begin(), least.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[s0] = 1;
      const int r0 = owner[s0];
      Cost delta = kInf;
      int s1 = 0;
      for (int s = 1; s <= n; ++s) {
        if (used[s]) continue;
        const Cost reduced = a(r0 - 1, s - 1) - u[r0] - v[s];
        if (reduced < least[s]) {
          least[s] = reduced;
          from[s] = s0;
        }
        if (least[s] < delta) {
          delta = least[s];
          s1 = s;
        }
      }
      for (int s = 0; s <= n; ++s) {
        if (used[s]) {
          u[owner[s]] += delta;
          v[s] -= delta;
        } else {
          least[s] -= delta;
        }
      }
      s0 = s1;
    } while (owner[s0] != 0);
    do {  // flip the alternating path back to the start
      const int s1 = from[s0];
      owner[s0] = owner[s1];
      s0 = s1;
    } while (s0 != 0);
  }
  std::vector<int> slot(n, -1);
  for (int s = 1; s <= n; ++s) slot[owner[s] - 1] = s - 1;
  return slot;
}

}  // namespace

std::vector<int> bottleneck_assignment(std::span<const double> cost, int n) {
  if (n < 0 || n > 100000 || cost.size() != static_cast<size_t>(n) * static_cast<size_t>(n))
    throw std::invalid_argument("bottleneck_assignment: " + std::to_string(cost.size()) + " costs for " + std::to_string(n) +
                                " x " + std::to_string(n));
  std::vector<Cost> c(cost.size());
  for (size_t k = 0; k < cost.size(); ++k) {
    if (!(std::isfinite(cost[k]) && cost[k] >= 0.0 && cost[k] < 1e6))
      throw std::invalid_argument("bottleneck_assignment: cost " + std::to_string(cost[k]) + " must be in [0, 1e6) m");
    c[k] = static_cast<Cost>(std::llround(cost[k] * 1e6));
  }
  if (n == 0) return {};
  // The least bottleneck: the smallest cost value under which every quadcopter still has a slot.
  std::vector<Cost> values = c;
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  std::vector<int> match;
  size_t lo = 0, hi = values.size() - 1;  // perfect at values[hi] (every pair allowed)
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    if (perfect_matching(c, n, values[mid], match)) hi = mid;
    else lo = mid + 1;
  }
  // Among the assignments within it, the least total.
  return least_total(c, n, values[lo]);
}

Mission::Mission(const Scenario& sc)
    : enabled_(sc.mission.enabled), has_leader_(sc.mission.enabled && sc.mission.has_leader), n_(sc.size()),
      speed_(sc.mission.leader.speed) {
  const LeaderSpec& l = sc.mission.leader;
  gain_.assign(n_, 0.0);
  controlled_.assign(n_, 0);
  for (int i = 0; i < n_; ++i) {
    controlled_[i] = sc.agents[i].controlled ? 1 : 0;
    const bool informed = l.informed_all || std::find(l.informed.begin(), l.informed.end(), i) != l.informed.end();
    if (has_leader_ && controlled_[i] && informed) gain_[i] = l.gain;
  }
  for (const auto& a : sc.agents) formation_.push_back(a.displacement);
  displacement_ = formation_;
  for (int i = 0; i < n_; ++i) slot_.push_back(i);
  path_ = {has_leader_ ? l.position : Eigen::Vector3d::Zero()};
  arc_ = {0.0};
  if (enabled_) events_ = sc.mission.events;
}

void Mission::add(MissionEvent e) {
  if (next_ > 0 && e.at < last_at_) e.at = last_at_;
  size_t at = static_cast<size_t>(next_);
  while (at < events_.size() && events_[at].at <= e.at) ++at;
  events_.insert(events_.begin() + static_cast<std::ptrdiff_t>(at), std::move(e));
  enabled_ = true;
}

bool Mission::advance(double t) {
  bool changed = false;
  while (next_ < static_cast<int>(events_.size()) && events_[next_].at <= t + 1e-9) {
    const MissionEvent& e = events_[next_];
    apply(e);
    changed = changed || e.kind == MissionEvent::Kind::kFormation;
    last_at_ = e.at;
    ++next_;
  }
  return changed;
}

void Mission::apply(const MissionEvent& e) {
  if (e.kind != MissionEvent::Kind::kFormation) {
    if (!has_leader_ || e.points.empty()) return;  // no leader to move (the loader refuses such a scenario)
    const Eigen::Vector3d start = leader(e.at);
    path_.assign(1, start);
    arc_.assign(1, 0.0);
    for (const auto& p : e.points) {
      arc_.push_back(arc_.back() + (p - path_.back()).norm());
      path_.push_back(p);
    }
    path_t0_ = e.at;
    path_event_ = next_;
    return;
  }
  if (static_cast<int>(e.formation.size()) != n_) return;  // refused by the loader and the command validator
  if (e.assign == MissionEvent::Assign::kOptimal) {
    // Bottleneck assignment among the controlled quadcopters of the slots they hold (a hovering
    // one keeps its slot), on the distance each would fly relative to the formation's reference
    // point: |new d_s - d_i now|. The same numbers in every quadcopter: the scenario's and the
    // commands' displacements and the slots so far.
    std::vector<int> who, free_slots;
    for (int i = 0; i < n_; ++i)
      if (controlled_[i]) {
        who.push_back(i);
        free_slots.push_back(slot_[i]);
      }
    std::sort(free_slots.begin(), free_slots.end());
    const int m = static_cast<int>(who.size());
    std::vector<double> cost(static_cast<size_t>(m) * m);
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b) cost[static_cast<size_t>(a) * m + b] = (e.formation[free_slots[b]] - displacement_[who[a]]).norm();
    const std::vector<int> pick = bottleneck_assignment(cost, m);
    for (int a = 0; a < m; ++a) slot_[who[a]] = free_slots[pick[a]];
  }
  formation_ = e.formation;
  for (int i = 0; i < n_; ++i) displacement_[i] = formation_[slot_[i]];
  formation_event_ = next_;
}

Eigen::Vector3d Mission::leader(double t) const {
  const double s = speed_ * std::max(0.0, t - path_t0_);
  if (path_.size() == 1 || s >= arc_.back()) return path_.back();
  size_t k = 1;
  while (k + 1 < arc_.size() && arc_[k] <= s) ++k;  // segment [k-1, k] holds s
  const double len = arc_[k] - arc_[k - 1];
  const double a = len > 0.0 ? (s - arc_[k - 1]) / len : 1.0;
  return (1.0 - a) * path_[k - 1] + a * path_[k];
}

bool Mission::arrived(double t) const { return speed_ * std::max(0.0, t - path_t0_) >= arc_.back(); }

void Mission::preview(double t, double dt, std::span<Eigen::Vector3d> out) const {
  for (size_t s = 0; s < out.size(); ++s) out[s] = leader(t + static_cast<double>(s) * dt);
}

double Mission::segment_time(double t) const {
  if (arrived(t)) return -1.0;
  const double s = speed_ * std::max(0.0, t - path_t0_);
  size_t k = 1;
  while (k + 1 < arc_.size() && arc_[k] <= s) ++k;
  return (s - arc_[k - 1]) / speed_;
}

double Mission::gain(int i) const { return i >= 0 && i < n_ ? gain_[i] : 0.0; }

std::vector<Eigen::Vector3d> Mission::leader_track(int steps, double dt) const {
  Mission copy = *this;
  std::vector<Eigen::Vector3d> track(static_cast<size_t>(std::max(0, steps) + 1));
  for (int k = 0; k <= steps; ++k) {
    copy.advance(k * dt);
    track[k] = copy.leader(k * dt);
  }
  return track;
}

void Mission::record(double t, MissionTrack& track) const {
  track.has_leader = has_leader_;
  track.leader.push_back(leader(t));
  track.arrived.push_back(arrived(t) ? 1 : 0);
  track.segment_time.push_back(segment_time(t));
  track.path_event.push_back(path_event_);
  track.formation_event.push_back(formation_event_);
  track.applied.push_back(next_);
  for (int i = 0; i < n_; ++i) {
    track.slot.push_back(slot_[i]);
    track.displacement.push_back(displacement_[i]);
  }
}

}  // namespace fmpc::sim
