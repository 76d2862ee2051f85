// Scenarios: the graph helpers, the checks and the entry points. A file's keys are read and
// checked as they enter (scenario_read.cpp); what needs the whole scenario is checked here, once.
// The key names are public interface (issue 3, section 2); scenario_keys() lists every one and
// docs/scenario.md's key tables are made from it.
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/scenario.hpp>

#include "scenario_io.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <queue>
#include <sstream>

namespace fmpc::sim {

using detail::format_number;
using detail::Reader;

int NetworkSettings::delay_steps(double dt) const {
  if (!(delay > 0.0)) return 0;
  return static_cast<int>(std::ceil(delay / dt - 1e-9));
}

int Scenario::steps() const { return static_cast<int>(std::llround(duration / dt)); }

std::vector<int> Scenario::neighbours(int i) const {
  std::vector<int> out;
  for (int j = 0; j < adjacency.cols(); ++j)
    if (adjacency(i, j) != 0) out.push_back(j);
  return out;
}

Eigen::MatrixXi complete_graph(int n) {
  Eigen::MatrixXi a = Eigen::MatrixXi::Ones(n, n);
  a.diagonal().setZero();
  return a;
}

Eigen::MatrixXi undirected_graph(int n, const std::vector<std::pair<int, int>>& edges) {
  Eigen::MatrixXi a = Eigen::MatrixXi::Zero(n, n);
  for (const auto& [i, j] : edges) a(i, j) = a(j, i) = 1;
  return a;
}

namespace {

//! Quadcopters reached from `root` along information flow (j -> i when adjacency(i, j) != 0).
std::vector<char> reached_from(const Eigen::MatrixXi& a, int root) {
  const int n = static_cast<int>(a.rows());
  std::vector<char> seen(n, 0);
  std::queue<int> q;
  q.push(root);
  seen[root] = 1;
  while (!q.empty()) {
    const int j = q.front();
    q.pop();
    for (int i = 0; i < n; ++i)
      if (a(i, j) != 0 && !seen[i]) {
        seen[i] = 1;
        q.push(i);
      }
  }
  return seen;
}

std::string list_ids(const std::vector<int>& ids) {
  std::string s = "[";
  for (size_t k = 0; k < ids.size(); ++k) s += (k ? ", " : "") + std::to_string(ids[k]);
  return s + "]";
}

//! A computed distance for a message: 4 significant digits.
std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

//! Every key's value of a scenario built or edited in code, as the reader checks a file's, and
//! what the reader checks of the lists and the graph's shape.
void check_keys(const Reader& r, const Scenario& s) {
  auto checked = [&](auto&& check) {
    try {
      check();
    } catch (const std::invalid_argument& e) {
      throw ScenarioError(r.file() + ": " + e.what());
    }
  };
  checked([&] {
    for (const ScenarioKey& k : scenario_keys())
      if (k.has_member() && k.active(s)) fields::check_member(*k.info, k.member(s), k.path);
    for (int i = 0; i < s.size(); ++i)
      for (const auto& f : agent_fields()) fields::check_member(f.info, f.member(s.agents[i]), Reader::index("agents", i) + "." + std::string(f.info.key));
    for (size_t k = 0; k < s.obstacles.size(); ++k)
      for (const auto& f : obstacle_fields()) {
        const bool round = s.obstacles[k].type != Obstacle::Type::kBox;
        if (f.info.key == "type" || (round ? f.info.key == "center" || f.info.key == "radius" : f.info.key == "min" || f.info.key == "max"))
          fields::check_member(f.info, f.member(s.obstacles[k]), Reader::index("obstacles", k) + "." + std::string(f.info.key));
      }
  });
  // A mission built in code: what the reader checks of each event and of the informed list.
  const MissionSpec& m = s.mission;
  for (size_t e = 0; e < m.events.size() && m.enabled; ++e) {
    const MissionEvent& ev = m.events[e];
    const std::string p = Reader::index("mission.events", e);
    checked([&] { fields::check_member(event_fields()[0].info, event_fields()[0].member(ev), p + ".at"); });
    const bool formation = ev.kind == MissionEvent::Kind::kFormation;
    const auto& list = formation ? ev.formation : ev.points;
    const std::string what = formation ? ".formation" : ev.kind == MissionEvent::Kind::kGoal ? ".goal" : ".waypoints";
    if (list.empty() || (ev.kind == MissionEvent::Kind::kGoal && list.size() != 1))
      r.fail(p + what, ev.kind == MissionEvent::Kind::kGoal ? "needs exactly one point" : "must not be empty");
    for (size_t q = 0; q < list.size(); ++q)
      if (!list[q].allFinite())
        r.fail(ev.kind == MissionEvent::Kind::kGoal ? p + what : Reader::index(p + what, q), "must be finite");
  }
  if (m.enabled && m.has_leader && !m.leader.informed_all)
    for (size_t q = 0; q < m.leader.informed.size(); ++q) {
      const int id = m.leader.informed[q];
      const std::string p = Reader::index("mission.leader.informed", q);
      if (id < 0 || id >= s.size()) r.fail(p, std::to_string(id) + " is not a quadcopter (0.." + std::to_string(s.size() - 1) + ")");
      for (size_t b = 0; b < q; ++b)
        if (m.leader.informed[b] == id) r.fail(p, "quadcopter " + std::to_string(id) + " is listed twice");
    }
  const int n = s.size();
  if (n < 1) r.fail("agents", "there must be at least one quadcopter");
  if (!plant_available(s.dynamics.model)) r.fail("dynamics.model", s.dynamics.model + " is not available in this build");
  if (s.adjacency.rows() != n || s.adjacency.cols() != n)
    r.fail("graph", "adjacency is " + std::to_string(s.adjacency.rows()) + " x " + std::to_string(s.adjacency.cols()) +
                        " but there are " + std::to_string(n) + " quadcopters");
  for (int i = 0; i < n; ++i)
    if (s.adjacency(i, i) != 0) r.fail("graph", "quadcopter " + std::to_string(i) + " receives from itself");
}

//! The rules of a mission across its keys and the rest of the scenario (issue 14): events in
//! time order, goals with a leader, formations of the swarm's size with slots D apart, informed
//! quadcopters that are controlled and from which the leader's information reaches every
//! controlled one, and (with a workspace) formations that fit in it wherever the leader takes them.
void check_mission(const Reader& r, const Scenario& s) {
  const MissionSpec& m = s.mission;
  if (!m.enabled) return;
  const int n = s.size();
  const auto& c = s.controller;
  const double d = c.collision.safety_distance;
  const bool planar = s.planar();
  if (m.has_leader) {
    std::vector<char> informed(n, m.leader.informed_all ? 1 : 0);
    for (size_t q = 0; q < m.leader.informed.size() && !m.leader.informed_all; ++q) {
      const int id = m.leader.informed[q];
      if (!s.agents[id].controlled)
        r.fail(Reader::index("mission.leader.informed", q),
               "quadcopter " + std::to_string(id) + " is not controlled: it hovers and cannot follow the leader");
      informed[id] = 1;
    }
    // The leader's information flows to the informed ones, then along the graph (j -> i when i
    // receives from j): every controlled quadcopter must be reached.
    std::vector<char> seen = informed;
    std::queue<int> q;
    for (int i = 0; i < n; ++i)
      if (seen[i]) q.push(i);
    while (!q.empty()) {
      const int j = q.front();
      q.pop();
      for (int i = 0; i < n; ++i)
        if (s.adjacency(i, j) != 0 && !seen[i]) {
          seen[i] = 1;
          q.push(i);
        }
    }
    std::vector<int> unreached;
    for (int i = 0; i < n; ++i)
      if (s.agents[i].controlled && !seen[i]) unreached.push_back(i);
    if (!unreached.empty())
      r.fail("mission.leader.informed", "quadcopters " + list_ids(unreached) +
                                            " hear neither the leader nor, through the graph, anyone who does");
  }
  // The formation in force and where the leader will hold, event by event (the set of
  // displacements is the same whatever the slots' assignment).
  std::vector<Eigen::Vector3d> formation;
  for (const auto& a : s.agents) formation.push_back(a.displacement);
  Eigen::Vector3d hold = m.leader.position;
  auto fits = [&](const Eigen::Vector3d& at, const std::string& p) {
    if (!m.has_leader || !c.workspace.enabled) return;
    for (size_t i = 0; i < formation.size(); ++i) {
      const Eigen::Vector3d x = at + formation[i];
      for (int a = 0; a < 3; ++a)
        if (x[a] < c.workspace.min[a] || x[a] > c.workspace.max[a])
          r.fail(p, "puts slot " + std::to_string(i) + " at [" + format_number(x.x()) + ", " + format_number(x.y()) + ", " +
                        format_number(x.z()) + "], outside controller.workspace");
    }
  };
  for (size_t e = 0; e < m.events.size(); ++e) {
    const MissionEvent& ev = m.events[e];
    const std::string p = Reader::index("mission.events", e);
    if (e > 0 && ev.at < m.events[e - 1].at)
      r.fail(p + ".at", format_number(ev.at) + " is before mission.events[" + std::to_string(e - 1) + "].at (" +
                            format_number(m.events[e - 1].at) + "): events must be in increasing time");
    if (ev.kind == MissionEvent::Kind::kFormation) {
      if (static_cast<int>(ev.formation.size()) != n)
        r.fail(p + ".formation", "has " + std::to_string(ev.formation.size()) + " displacements but there are " +
                                     std::to_string(n) + " quadcopters");
      for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b) {
          const double dist = plane_distance(ev.formation[a], ev.formation[b], planar);
          if (dist < d)
            r.fail(Reader::index(p + ".formation", b), "is " + short_number(dist) + " m from formation[" + std::to_string(a) +
                                                           "], closer than controller.collision.safety_distance (" +
                                                           format_number(d) + ")" + (planar ? " in the x-y plane" : ""));
        }
      formation = ev.formation;
      fits(hold, p + ".formation");
      continue;
    }
    if (!m.has_leader)
      r.fail(p + (ev.kind == MissionEvent::Kind::kGoal ? ".goal" : ".waypoints"),
             "moves the leader, and there is none: give mission.leader (every key of it has a default: `leader: {}`)");
    for (size_t q = 0; q < ev.points.size(); ++q)
      fits(ev.points[q], p + (ev.kind == MissionEvent::Kind::kGoal ? ".goal" : Reader::index(".waypoints", q)));
    hold = ev.points.back();
  }
}

}  // namespace

Eigen::Vector3d default_leader_position(const Scenario& s) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& a : s.agents) sum += a.position - a.displacement;
  return s.agents.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(s.agents.size()));
}

int spanning_tree_root(const Eigen::MatrixXi& adjacency) {
  const int n = static_cast<int>(adjacency.rows());
  for (int root = 0; root < n; ++root) {
    const auto seen = reached_from(adjacency, root);
    if (std::all_of(seen.begin(), seen.end(), [](char c) { return c != 0; })) return root;
  }
  return -1;
}

std::vector<std::string> detail::check_whole(const Scenario& s) {
  const Reader r(s.source.empty() ? std::string("scenario") : s.source);
  std::vector<std::string> warnings;
  const auto& c = s.controller;
  const int n = s.size();
  // The rules across keys, the scenario's and the controller's.
  for (const auto& rule : scenario_relations())
    if (const std::string p = rule.problem(s); !p.empty()) r.fail(std::string(rule.key), p);
  for (const auto& rule : controller_relations())
    if (const std::string p = rule.problem(c); !p.empty()) r.fail("controller." + std::string(rule.key), p);
  // Assumption 3: a directed spanning tree. Information flows j -> i when i receives from j.
  if (spanning_tree_root(s.adjacency) < 0) {
    int best = 0;
    std::vector<char> best_seen;
    for (int root = 0; root < n; ++root) {
      auto seen = reached_from(s.adjacency, root);
      if (best_seen.empty() || std::count(seen.begin(), seen.end(), 1) > std::count(best_seen.begin(), best_seen.end(), 1)) {
        best = root;
        best_seen = std::move(seen);
      }
    }
    std::vector<int> unreached;
    for (int i = 0; i < n; ++i)
      if (!best_seen[i]) unreached.push_back(i);
    r.fail("graph", "has no spanning tree (Assumption 3): no quadcopter's information reaches all the others "
                    "(row i of the adjacency lists whom i receives from); the best root, quadcopter " +
                        std::to_string(best) + ", does not reach " + list_ids(unreached));
  }
  validate_dynamics(s);  // the model's own keys (dyn/: docs/scenario.md, dynamics (mujoco))
  check_mission(r, s);

  // Start configuration: quadcopters apart by D (in the collision plane), outside every obstacle.
  const bool planar = s.planar();
  const double d = c.collision.safety_distance;
  // Sort by x so that only nearby pairs are compared (cheap for large generated swarms too).
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return s.agents[a].position.x() < s.agents[b].position.x(); });
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const int i = order[a], j = order[b];
      if (s.agents[j].position.x() - s.agents[i].position.x() >= d) break;
      const double dist = plane_distance(s.agents[i].position, s.agents[j].position, planar);
      if (dist < d)
        r.fail(Reader::index("agents", std::max(i, j)) + ".position",
               "starts " + short_number(dist) + " m from quadcopter " + std::to_string(std::min(i, j)) +
                   ", closer than controller.collision.safety_distance (" + format_number(d) + ")" +
                   (planar ? " in the x-y plane" : ""));
    }
  for (int i = 0; i < n; ++i)
    for (size_t k = 0; k < s.obstacles.size(); ++k) {
      const double cl = clearance(s.obstacles[k], s.agents[i].position, planar);
      const std::string p = Reader::index("agents", i) + ".position";
      if (cl <= 0.0) r.fail(p, "starts inside obstacles[" + std::to_string(k) + "]");
      if (cl < d)
        warnings.push_back(r.file() + ": " + p + ": starts " + short_number(cl) + " m from obstacles[" +
                           std::to_string(k) + "], closer than the safety distance (" + format_number(d) +
                           "); counted as a collision at step 0");
    }
  if (c.workspace.enabled)
    for (int i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a)
        if (s.agents[i].position[a] < c.workspace.min[a] || s.agents[i].position[a] > c.workspace.max[a])
          r.fail(Reader::index("agents", i) + ".position", "starts outside controller.workspace");
  return warnings;
}

std::vector<std::string> validate_scenario(const Scenario& s) {
  check_keys(Reader(s.source.empty() ? std::string("scenario") : s.source), s);
  return detail::check_whole(s);
}

Scenario parse_scenario(const std::string& text, const std::string& filename, std::vector<std::string>* warnings) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ScenarioError(filename + ": line " + std::to_string(e.mark.line + 1) + ", column " +
                        std::to_string(e.mark.column + 1) + ": not valid YAML: " + e.msg);
  }
  Scenario s;
  try {
    s = detail::read_scenario(root, filename);  // every key checked as it enters
  } catch (const YAML::Exception& e) {  // e.g. a malformed node deep inside
    throw ScenarioError(filename + ": " + e.what());
  }
  std::vector<std::string> w = detail::check_whole(s);  // and what needs them all, once
  if (warnings != nullptr) *warnings = std::move(w);
  return s;
}

std::vector<Eigen::Vector3d> load_points(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ScenarioError(path + ": cannot be opened");
  std::ostringstream ss;
  ss << f.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(ss.str());
  } catch (const YAML::Exception& e) {
    throw ScenarioError(path + ": line " + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  const Reader r(path);
  if (!root.IsSequence() || root.size() == 0) r.fail("", "expected a non-empty list of [x, y, z] points, got " + Reader::describe(root));
  std::vector<Eigen::Vector3d> points;
  for (size_t k = 0; k < root.size(); ++k) points.push_back(r.vec3(root[k], Reader::index("", k)));
  return points;
}

Scenario load_scenario(const std::string& path, std::vector<std::string>* warnings) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ScenarioError(path + ": cannot be opened");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_scenario(ss.str(), path, warnings);
}

}  // namespace fmpc::sim
