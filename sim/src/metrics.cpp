#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/simulator.hpp>

#include "yaml_read.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <span>
#include <stdexcept>

namespace fmpc::sim {

namespace {

//! Nearest-rank percentile of a sorted sample.
double percentile(const std::vector<float>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const size_t rank = static_cast<size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::clamp<size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

Summary summarize(const Scenario& sc, const Trajectory& tr) {
  Summary s;
  const int n = tr.agents;
  const int records = tr.records();
  if (n != sc.size()) throw std::invalid_argument("summarize: trajectory has " + std::to_string(n) +
                                                  " quadcopters, scenario " + std::to_string(sc.size()));
  s.steps = records;
  if (records == 0) return s;
  s.final_time = tr.time.back();
  s.stopped_early = tr.stopped_early;
  const bool planar = sc.planar();
  const double D = sc.controller.collision.safety_distance;
  const double E = sc.controller.connectivity.max_distance;
  const bool connectivity_on = sc.controller.connectivity.constraints != ConstraintMode::kNone;
  constexpr double kSlack = 1e-9;  // rounding only: a distance of exactly D is safe

  // Edges as unordered pairs (either direction of communication).
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (sc.adjacency(i, j) != 0 || sc.adjacency(j, i) != 0) edges.emplace_back(i, j);

  double min_agent = std::numeric_limits<double>::infinity();
  double min_obstacle = std::numeric_limits<double>::infinity();
  double max_edge = 0.0;
  int last_unconverged = -1;
  std::vector<char> colliding(n);
  // Issue 14: with a mission, the formation error is the mission's (displacements in force, the
  // leader), and each record's safety figures are kept for the events' windows.
  const MissionTrack& mt = tr.mission;
  const bool mission = mt.records() == records && records > 0;
  struct RecordSafety {
    double min_agent = std::numeric_limits<double>::infinity(), max_edge = 0.0, error = 0.0;
    int collisions = 0, violations = 0;
  };
  std::vector<RecordSafety> per_record(mission ? records : 0);
  for (int r = 0; r < records; ++r) {
    const std::span<const Eigen::Vector3d> x(&tr.x(r, 0), static_cast<size_t>(n));
    const double err = mission ? formation_error(x, std::span<const Eigen::Vector3d>(&mt.displacement[static_cast<size_t>(r) * n], n),
                                                 sc.agents, mt.has_leader ? &mt.leader[r] : nullptr)
                               : formation_error(x, sc.agents);
    const double min_before = min_agent, edge_before = max_edge;
    const int collisions_before = s.collisions, violations_before = s.connectivity_violations;
    if (mission) {  // this record's own extremes: start from nothing
      min_agent = std::numeric_limits<double>::infinity();
      max_edge = 0.0;
    }
    if (err > sc.success.formation_tolerance) last_unconverged = r;
    if (r == records - 1) s.final_formation_error = err;
    std::fill(colliding.begin(), colliding.end(), 0);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const double d = plane_distance(x[i], x[j], planar);
        min_agent = std::min(min_agent, d);
        if (d < D - kSlack) colliding[i] = colliding[j] = 1;
      }
    for (int i = 0; i < n; ++i)
      for (const auto& o : sc.obstacles) {
        const double c = clearance(o, x[i], planar);
        min_obstacle = std::min(min_obstacle, c);
        if (c < D - kSlack) colliding[i] = 1;
      }
    s.collisions += static_cast<int>(std::count(colliding.begin(), colliding.end(), 1));
    for (const auto& [i, j] : edges) {
      const double d = (x[i] - x[j]).norm();
      max_edge = std::max(max_edge, d);
      if (connectivity_on && d > E + kSlack) ++s.connectivity_violations;
    }
    if (mission) {
      per_record[r] = {min_agent, max_edge, err, s.collisions - collisions_before, s.connectivity_violations - violations_before};
      min_agent = std::min(min_agent, min_before);
      max_edge = std::max(max_edge, edge_before);
    }
  }
  if (last_unconverged < records - 1) s.converged_step = tr.step[last_unconverged + 1];
  if (n > 1) s.min_agent_distance = min_agent;
  if (!sc.obstacles.empty()) s.min_obstacle_clearance = min_obstacle;
  if (!edges.empty()) s.max_edge_distance = max_edge;
  s.success = s.converged_step.has_value() && s.collisions == 0 && s.connectivity_violations == 0;
  if (mission) {
    Summary::MissionResult m;
    const int events = static_cast<int>(mt.events.size());
    for (int e = 0; e < events; ++e) {
      const MissionEvent& ev = mt.events[e];
      Summary::Event out;
      out.index = e;
      out.at = ev.at;
      out.kind = ev.kind == MissionEvent::Kind::kGoal ? "goal" : ev.kind == MissionEvent::Kind::kWaypoints ? "waypoints" : "formation";
      out.points = ev.kind == MissionEvent::Kind::kFormation ? ev.formation : ev.points;
      out.assign = ev.kind != MissionEvent::Kind::kFormation ? "" : ev.assign == MissionEvent::Assign::kOptimal ? "optimal" : "keep";
      const double end = e + 1 < events ? mt.events[e + 1].at : std::numeric_limits<double>::infinity();
      const bool path = ev.kind != MissionEvent::Kind::kFormation;
      for (int r = 0; r < records; ++r) {
        const double t = tr.time[r];
        if (t < ev.at - 1e-9) continue;
        if (t < end - 1e-9) {  // the event's window
          const RecordSafety& q = per_record[r];
          if (n > 1) out.min_agent_distance = std::min(out.min_agent_distance.value_or(q.min_agent), q.min_agent);
          if (!edges.empty()) out.max_edge_distance = std::max(out.max_edge_distance.value_or(q.max_edge), q.max_edge);
          out.collisions += q.collisions;
          out.connectivity_violations += q.violations;
        }
        const bool in_force = path ? mt.path_event[r] == e && mt.arrived[r] : mt.formation_event[r] == e;
        if (!out.reached_at && in_force && per_record[r].error <= sc.success.formation_tolerance) out.reached_at = t;
      }
      m.events.push_back(out);
    }
    if (mt.has_leader) {
      double sum_all = 0.0, sum_steady = 0.0;
      for (int r = 0; r < records; ++r) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int count = 0;
        for (int i = 0; i < n; ++i)
          if (sc.agents[i].controlled) {
            mean += tr.x(r, i) - mt.displacement[static_cast<size_t>(r) * n + i];
            ++count;
          }
        if (count == 0) break;
        const double err = (mean / count - mt.leader[r]).norm();
        ++m.reference_point.records;
        sum_all += err * err;
        m.reference_point.max = std::max(m.reference_point.max, err);
        if (mt.segment_time[r] >= kSteadyTime) {
          ++m.steady_tracking.records;
          sum_steady += err * err;
          m.steady_tracking.max = std::max(m.steady_tracking.max, err);
        }
      }
      if (m.reference_point.records > 0) m.reference_point.rms = std::sqrt(sum_all / m.reference_point.records);
      if (m.steady_tracking.records > 0) m.steady_tracking.rms = std::sqrt(sum_steady / m.steady_tracking.records);
    }
    s.mission = std::move(m);
  }

  std::vector<float> times;
  times.reserve(static_cast<size_t>(records) * n);
  double rough = 0.0;
  long rough_count = 0;
  s.path_length.assign(n, 0.0);
  for (int r = 0; r < records; ++r)
    for (int i = 0; i < n; ++i) {
      const AgentStatus st = tr.s(r, i);
      ++s.statuses[to_string(st)];
      if (st != AgentStatus::kUncontrolled) times.push_back(tr.us(r, i));
      if (r + 1 < records) {
        s.path_length[i] += (tr.x(r + 1, i) - tr.x(r, i)).norm();
        if (st != AgentStatus::kUncontrolled) {
          rough += (tr.u(r + 1, i) - tr.u(r, i)).squaredNorm();
          ++rough_count;
        }
      }
    }
  s.command_roughness = rough_count ? std::sqrt(rough / static_cast<double>(rough_count)) : 0.0;
  std::sort(times.begin(), times.end());
  if (!times.empty()) {
    s.solve_us.median = percentile(times, 0.5);
    s.solve_us.p99 = percentile(times, 0.99);
    s.solve_us.max = times.back();
  }
  return s;
}

std::string trajectory_csv(const Trajectory& tr) {
  std::string out;
  const size_t rows = static_cast<size_t>(tr.records()) * tr.agents;
  out.reserve(64 + rows * 110);
  out += "step,t,agent,x,y,z,ux,uy,uz,status,solve_us\n";
  char buf[64];
  auto put_int = [&](long v) {
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
  };
  auto put_fixed = [&](double v, int digits) {
    if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0.0;  // no "-0.000000"
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, digits);
    out.append(buf, r.ptr);
  };
  for (int r = 0; r < tr.records(); ++r)
    for (int i = 0; i < tr.agents; ++i) {
      put_int(tr.step[r]);
      out += ',';
      put_fixed(tr.time[r], 4);
      out += ',';
      put_int(i);
      for (int a = 0; a < 3; ++a) {
        out += ',';
        put_fixed(tr.x(r, i)[a], 6);
      }
      for (int a = 0; a < 3; ++a) {
        out += ',';
        put_fixed(tr.u(r, i)[a], 6);
      }
      out += ',';
      out += to_string(tr.s(r, i));
      out += ',';
      put_fixed(tr.us(r, i), 1);
      out += '\n';
    }
  return out;
}

std::string summary_json(const Summary& s, const Scenario& sc) {
  using nlohmann::ordered_json;
  auto opt = [](const auto& v) -> ordered_json { return v ? ordered_json(*v) : ordered_json(nullptr); };
  ordered_json j;
  j["scenario"] = sc.name;
  j["seed"] = sc.seed;
  j["success"] = s.success;
  j["converged_step"] = opt(s.converged_step);
  j["final_formation_error"] = s.final_formation_error;
  j["min_agent_distance"] = opt(s.min_agent_distance);
  j["min_obstacle_clearance"] = opt(s.min_obstacle_clearance);
  j["max_edge_distance"] = opt(s.max_edge_distance);
  j["collisions"] = s.collisions;
  j["connectivity_violations"] = s.connectivity_violations;
  j["steps"] = s.steps;
  j["final_time"] = s.final_time;
  j["stopped_early"] = s.stopped_early;
  j["solve_us"] = {{"median", s.solve_us.median}, {"p99", s.solve_us.p99}, {"max", s.solve_us.max}};
  j["statuses"] = ordered_json::object();
  for (const auto& [k, v] : s.statuses) j["statuses"][k] = v;
  j["path_length"] = s.path_length;
  j["command_roughness"] = s.command_roughness;
  j["safety_distance"] = sc.controller.collision.safety_distance;
  j["max_distance"] = sc.controller.connectivity.max_distance;
  j["formation_tolerance"] = sc.success.formation_tolerance;
  if (s.mission) {  // issue 14: only with a mission (every other summary.json unchanged)
    ordered_json events = ordered_json::array();
    auto points = [](const std::vector<Eigen::Vector3d>& list) {
      ordered_json a = ordered_json::array();
      for (const auto& p : list) a.push_back({p.x(), p.y(), p.z()});
      return a;
    };
    for (const auto& e : s.mission->events)
      events.push_back({{"index", e.index},
                        {"at", e.at},
                        {"kind", e.kind},
                        {e.kind == "formation" ? "formation" : "points", points(e.points)},
                        {"assign", e.assign.empty() ? ordered_json(nullptr) : ordered_json(e.assign)},
                        {"reached_at", opt(e.reached_at)},
                        {"min_agent_distance", opt(e.min_agent_distance)},
                        {"max_edge_distance", opt(e.max_edge_distance)},
                        {"collisions", e.collisions},
                        {"connectivity_violations", e.connectivity_violations}});
    auto error = [](const Summary::MissionResult::Error& e) {
      return ordered_json{{"records", e.records}, {"rms", e.rms}, {"max", e.max}};
    };
    j["mission"] = {{"events", events},
                    {"reference_point_error", error(s.mission->reference_point)},
                    {"steady_tracking_error", error(s.mission->steady_tracking)},
                    {"steady_after", kSteadyTime}};
  }
  return j.dump(2) + "\n";
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write " + tmp);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    if (!f) throw std::runtime_error("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
}

std::string mission_csv(const Trajectory& tr) {
  const MissionTrack& mt = tr.mission;
  if (mt.records() == 0 || mt.records() != tr.records()) return "";
  std::string out = "step,t,leader_x,leader_y,leader_z,event";
  for (int i = 0; i < tr.agents; ++i) out += ",slot_" + std::to_string(i);
  out += '\n';
  char buf[64];
  for (int r = 0; r < mt.records(); ++r) {
    std::snprintf(buf, sizeof buf, "%d,%.4f", tr.step[r], tr.time[r]);
    out += buf;
    for (int a = 0; a < 3; ++a) {
      out += ',';
      if (mt.has_leader) {
        const double v = std::abs(mt.leader[r][a]) < 5e-7 ? 0.0 : mt.leader[r][a];  // no "-0.000000"
        std::snprintf(buf, sizeof buf, "%.6f", v);
        out += buf;
      }
    }
    out += ',' + std::to_string(mt.applied[r] - 1);
    for (int i = 0; i < tr.agents; ++i) out += ',' + std::to_string(mt.slot[static_cast<size_t>(r) * tr.agents + i]);
    out += '\n';
  }
  return out;
}

void write_run(const std::string& dir, const Scenario& sc, const Trajectory& tr, const Summary& s) {
  std::filesystem::create_directories(dir);
  write_file_atomic(dir + "/scenario.yaml", write_scenario(sc));
  write_file_atomic(dir + "/trajectory.csv", trajectory_csv(tr));
  if (const std::string m = mission_csv(tr); !m.empty()) write_file_atomic(dir + "/mission.csv", m);
  write_file_atomic(dir + "/summary.json", summary_json(s, sc));
}

}  // namespace fmpc::sim
