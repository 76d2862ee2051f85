// Scenario files: parsing (with "file: key.path: problem" messages), validation, writing.
// The key names are public interface (issue 3, section 2); docs/scenario.md documents every one.
#include <fmpc/mpc/message.hpp>
#include <fmpc/sim/plant.hpp>
#include <fmpc/sim/scenario.hpp>

#include "yaml_read.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <queue>
#include <sstream>

namespace fmpc::sim {

using detail::format_number;
using detail::Reader;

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

const std::vector<std::string> kTopKeys = {"name", "seed", "dt", "duration", "agents", "graph", "obstacles",
                                           "controller", "noise", "success", "dynamics"};
const std::vector<std::string> kControllerKeys = {
    "formulation", "architecture", "neighbour_prediction", "reference", "prediction_horizon", "control_horizon",
    "first_penalized_step", "consensus_weight", "control_weight", "velocity_limit", "acceleration_limit", "collision", "connectivity",
    "workspace", "deadlock", "max_neighbours", "max_sensed", "max_obstacles", "second_pass", "reference_step", "fast_path"};

ConstraintMode constraint_mode(const std::string& s) {
  if (s == "none") return ConstraintMode::kNone;
  if (s == "hard") return ConstraintMode::kHard;
  if (s == "soft") return ConstraintMode::kSoft;
  return ConstraintMode::kBoth;
}
const std::vector<std::string> kModes = {"none", "hard", "soft", "both"};
const std::vector<std::string> kForms = {"per_step", "averaged"};

struct Parser {
  Reader r;
  Scenario s;
  bool explicit_max_neighbours = false;
  bool explicit_max_sensed = false;

  explicit Parser(const std::string& file) : r(file) { s.source = file; }

  void agents(const YAML::Node& n) {
    if (!n.IsSequence() || n.size() == 0) r.fail("agents", "expected a non-empty list of quadcopters, got " + Reader::describe(n));
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = Reader::index("agents", i);
      r.keys(n[i], p, {"position", "displacement", "controlled"});
      AgentSpec a;
      a.position = r.vec3(r.required(n[i], p, "position"), p + ".position");
      a.displacement = r.vec3(r.required(n[i], p, "displacement"), p + ".displacement");
      if (n[i]["controlled"]) a.controlled = r.boolean(n[i]["controlled"], p + ".controlled");
      s.agents.push_back(a);
    }
  }

  int index_in_range(const YAML::Node& n, const std::string& path) const {
    return static_cast<int>(r.integer(n, path, 0, s.size() - 1));
  }

  void graph(const YAML::Node& n) {
    const int count = s.size();
    if (n.IsScalar()) {
      r.choice(n, "graph", {"complete"});
      s.adjacency = complete_graph(count);
      return;
    }
    r.keys(n, "graph", {"edges", "adjacency"});
    if (n["edges"] && n["adjacency"]) r.fail("graph", "give either edges or adjacency, not both");
    if (n["edges"]) {
      const YAML::Node e = n["edges"];
      if (!e.IsSequence()) r.fail("graph.edges", "expected a list of [i, j] pairs, got " + Reader::describe(e));
      s.adjacency = Eigen::MatrixXi::Zero(count, count);
      for (size_t k = 0; k < e.size(); ++k) {
        const std::string p = Reader::index("graph.edges", k);
        if (!e[k].IsSequence() || e[k].size() != 2) r.fail(p, "expected a pair [i, j], got " + Reader::describe(e[k]));
        const int i = index_in_range(e[k][0], p + "[0]");
        const int j = index_in_range(e[k][1], p + "[1]");
        if (i == j) r.fail(p, "an edge must join two different quadcopters, got [" + std::to_string(i) + ", " + std::to_string(j) + "]");
        s.adjacency(i, j) = s.adjacency(j, i) = 1;
      }
    } else if (n["adjacency"]) {
      const YAML::Node a = n["adjacency"];
      if (!a.IsSequence() || a.size() == 0) r.fail("graph.adjacency", "expected a list of rows, got " + Reader::describe(a));
      const size_t rows = a.size();
      for (size_t i = 0; i < rows; ++i)
        if (!a[i].IsSequence() || a[i].size() != rows)
          r.fail(Reader::index("graph.adjacency", i),
                 "has " + (a[i].IsSequence() ? std::to_string(a[i].size()) + " entries" : Reader::describe(a[i])) +
                     " but the matrix has " + std::to_string(rows) + " rows (it must be square)");
      if (static_cast<int>(rows) != count)
        r.fail("graph.adjacency", "is " + std::to_string(rows) + " x " + std::to_string(rows) + " but there are " +
                                      std::to_string(count) + " quadcopters");
      s.adjacency = Eigen::MatrixXi::Zero(count, count);
      for (int i = 0; i < count; ++i)
        for (int j = 0; j < count; ++j) {
          const std::string p = Reader::index(Reader::index("graph.adjacency", i), j);
          const int v = static_cast<int>(r.integer(a[i][j], p, 0, 1));
          if (i == j && v != 0) r.fail(p, "a quadcopter cannot receive from itself (the diagonal must be 0)");
          s.adjacency(i, j) = v;
        }
    } else {
      r.fail("graph", "expected 'complete', {edges: [[i, j], ...]} or {adjacency: [[...], ...]}");
    }
  }

  void obstacles(const YAML::Node& n) {
    if (n.IsNull()) return;
    if (!n.IsSequence()) r.fail("obstacles", "expected a list, got " + Reader::describe(n));
    for (size_t k = 0; k < n.size(); ++k) {
      const std::string p = Reader::index("obstacles", k);
      if (!n[k].IsMap()) r.fail(p, "expected a mapping, got " + Reader::describe(n[k]));
      const std::string type = r.choice(r.required(n[k], p, "type"), p + ".type", {"sphere", "cylinder", "box"});
      if (type == "sphere") {
        r.keys(n[k], p, {"type", "center", "radius"});
        const Eigen::Vector3d c = r.vec3(r.required(n[k], p, "center"), p + ".center");
        s.obstacles.push_back(Obstacle::sphere(c, r.non_negative(r.required(n[k], p, "radius"), p + ".radius")));
      } else if (type == "cylinder") {
        r.keys(n[k], p, {"type", "center", "radius"});
        const Eigen::Vector2d c = r.vector(r.required(n[k], p, "center"), p + ".center", 2);
        s.obstacles.push_back(Obstacle::cylinder(c, r.non_negative(r.required(n[k], p, "radius"), p + ".radius")));
      } else {
        r.keys(n[k], p, {"type", "min", "max"});
        const Eigen::Vector3d lo = r.vec3(r.required(n[k], p, "min"), p + ".min");
        const Eigen::Vector3d hi = r.vec3(r.required(n[k], p, "max"), p + ".max");
        for (int a = 0; a < 3; ++a)
          if (!(lo[a] <= hi[a]))
            r.fail(p + ".min", "[" + std::to_string(a) + "] " + format_number(lo[a]) + " must not exceed max[" +
                                   std::to_string(a) + "] " + format_number(hi[a]));
        s.obstacles.push_back(Obstacle::box(lo, hi));
      }
    }
  }

  void collision(const YAML::Node& n) {
    const std::string p = "controller.collision";
    r.keys(n, p, {"constraints", "safety_distance", "gain", "plane", "sensing_radius", "form", "soft_range", "margin"});
    auto& c = s.controller.collision;
    if (n["constraints"]) c.constraints = constraint_mode(r.choice(n["constraints"], p + ".constraints", kModes));
    if (n["safety_distance"]) c.safety_distance = r.positive(n["safety_distance"], p + ".safety_distance");
    if (n["gain"]) c.gain = r.positive(n["gain"], p + ".gain");
    if (n["plane"]) c.plane = r.choice(n["plane"], p + ".plane", {"xy", "xyz"}) == "xy" ? Plane::kXY : Plane::kXYZ;
    if (n["sensing_radius"]) c.sensing_radius = r.positive(n["sensing_radius"], p + ".sensing_radius", true);
    if (n["form"]) c.form = r.choice(n["form"], p + ".form", kForms) == "per_step" ? DistanceForm::kPerStep : DistanceForm::kAveraged;
    if (n["soft_range"]) c.soft_range = r.positive(n["soft_range"], p + ".soft_range", true);
    if (n["margin"]) c.margin = r.non_negative(n["margin"], p + ".margin");
  }

  void connectivity(const YAML::Node& n) {
    const std::string p = "controller.connectivity";
    r.keys(n, p, {"constraints", "max_distance", "gain", "form", "soft_range"});
    auto& c = s.controller.connectivity;
    if (n["constraints"]) c.constraints = constraint_mode(r.choice(n["constraints"], p + ".constraints", kModes));
    if (n["max_distance"]) c.max_distance = r.positive(n["max_distance"], p + ".max_distance");
    if (n["gain"]) c.gain = r.positive(n["gain"], p + ".gain");
    if (n["form"]) c.form = r.choice(n["form"], p + ".form", kForms) == "per_step" ? DistanceForm::kPerStep : DistanceForm::kAveraged;
    if (n["soft_range"]) c.soft_range = r.positive(n["soft_range"], p + ".soft_range", true);
  }

  void controller(const YAML::Node& n) {
    const std::string p = "controller";
    r.keys(n, p, kControllerKeys);
    auto& c = s.controller;
    // `formulation` first: it sets the defaults of the keys below, which then override them.
    if (n["formulation"])
      c.apply_formulation_defaults(r.choice(n["formulation"], p + ".formulation", {"robust", "paper"}) == "robust"
                                       ? Formulation::kRobust : Formulation::kPaper);
    if (n["architecture"])
      c.architecture = r.choice(n["architecture"], p + ".architecture", {"distributed", "decentralized"}) == "distributed"
                           ? Architecture::kDistributed : Architecture::kDecentralized;
    if (n["neighbour_prediction"])
      c.neighbour_prediction = r.choice(n["neighbour_prediction"], p + ".neighbour_prediction", {"plan", "first_input"}) == "plan"
                                   ? NeighbourPrediction::kPlan : NeighbourPrediction::kFirstInput;
    if (n["reference"])
      c.reference = r.choice(n["reference"], p + ".reference", {"dynamic", "predefined"}) == "dynamic"
                        ? ReferenceKind::kDynamic : ReferenceKind::kPredefined;
    if (n["prediction_horizon"])
      c.prediction_horizon = static_cast<int>(r.integer(n["prediction_horizon"], p + ".prediction_horizon", 1, kMaxHorizon));
    if (n["control_horizon"])
      c.control_horizon = static_cast<int>(r.integer(n["control_horizon"], p + ".control_horizon", 1, kMaxHorizon));
    if (n["first_penalized_step"])
      c.first_penalized_step = static_cast<int>(r.integer(n["first_penalized_step"], p + ".first_penalized_step", 1, kMaxHorizon));
    if (const YAML::Node w = n["consensus_weight"]) {
      const std::string q = p + ".consensus_weight";
      if (w.IsMap()) {
        r.keys(w, q, {"min", "max", "error_threshold"});
        c.consensus_weight.min = r.positive(r.required(w, q, "min"), q + ".min");
        c.consensus_weight.max = r.positive(r.required(w, q, "max"), q + ".max");
        if (w["error_threshold"]) c.consensus_weight.error_threshold = r.non_negative(w["error_threshold"], q + ".error_threshold");
        if (c.consensus_weight.max < c.consensus_weight.min)
          r.fail(q + ".max", format_number(c.consensus_weight.max) + " must not be less than min (" +
                                 format_number(c.consensus_weight.min) + ")");
        if (c.consensus_weight.max != c.consensus_weight.min && !(c.consensus_weight.error_threshold > 0.0))
          r.fail(q, "error_threshold (> 0) is required when min != max (Eq. 34)");
      } else {
        c.consensus_weight.min = c.consensus_weight.max = r.positive(w, q);
      }
    }
    if (n["control_weight"]) c.control_weight = r.non_negative(n["control_weight"], p + ".control_weight");
    if (const YAML::Node v = n["velocity_limit"]) {
      const std::string q = p + ".velocity_limit";
      if (v.IsSequence()) {
        const Eigen::VectorXd b = r.vector(v, q, 2);
        if (!(b[0] < b[1])) r.fail(q, "minimum " + format_number(b[0]) + " must be less than maximum " + format_number(b[1]));
        c.velocity_min.setConstant(b[0]);
        c.velocity_max.setConstant(b[1]);
      } else {
        const double b = r.positive(v, q);
        c.velocity_min.setConstant(-b);
        c.velocity_max.setConstant(b);
      }
    }
    if (const YAML::Node v = n["acceleration_limit"]) {
      // Input-rate limit (issue 5): a > 0 for [-a, a], or [min, max] with min < 0 < max [m/s^2].
      const std::string q = p + ".acceleration_limit";
      if (v.IsSequence()) {
        const Eigen::VectorXd b = r.vector(v, q, 2);
        if (!(b[0] < 0.0)) r.fail(q, "minimum " + format_number(b[0]) + " must be less than 0");
        if (!(b[1] > 0.0)) r.fail(q, "maximum " + format_number(b[1]) + " must be greater than 0");
        c.acceleration_min.setConstant(b[0]);
        c.acceleration_max.setConstant(b[1]);
      } else {
        const double b = r.positive(v, q);
        c.acceleration_min.setConstant(-b);
        c.acceleration_max.setConstant(b);
      }
    }
    if (n["collision"]) collision(n["collision"]);
    if (n["connectivity"]) connectivity(n["connectivity"]);
    if (const YAML::Node w = n["workspace"]) {
      const std::string q = p + ".workspace";
      r.keys(w, q, {"enabled", "min", "max"});
      c.workspace.enabled = w["enabled"] ? r.boolean(w["enabled"], q + ".enabled") : true;
      if (c.workspace.enabled) {
        c.workspace.min = r.vec3(r.required(w, q, "min"), q + ".min");
        c.workspace.max = r.vec3(r.required(w, q, "max"), q + ".max");
        for (int a = 0; a < 3; ++a)
          if (!(c.workspace.min[a] < c.workspace.max[a]))
            r.fail(q + ".min", "[" + std::to_string(a) + "] " + format_number(c.workspace.min[a]) +
                                   " must be less than max[" + std::to_string(a) + "] " + format_number(c.workspace.max[a]));
      }
    }
    if (const YAML::Node d = n["deadlock"]) {
      const std::string q = p + ".deadlock";
      r.keys(d, q, {"enabled", "shift", "activation_range", "error_threshold"});
      if (d["enabled"]) c.deadlock.enabled = r.boolean(d["enabled"], q + ".enabled");
      if (d["shift"]) c.deadlock.shift = r.non_negative(d["shift"], q + ".shift");
      if (d["activation_range"]) c.deadlock.activation_range = r.non_negative(d["activation_range"], q + ".activation_range");
      if (d["error_threshold"]) c.deadlock.error_threshold = r.non_negative(d["error_threshold"], q + ".error_threshold");
    }
    if (n["max_neighbours"]) {
      c.max_neighbours = static_cast<int>(r.integer(n["max_neighbours"], p + ".max_neighbours", 0, 100000));
      explicit_max_neighbours = true;
    }
    if (n["max_sensed"]) {
      c.max_sensed = static_cast<int>(r.integer(n["max_sensed"], p + ".max_sensed", 0, 100000));
      explicit_max_sensed = true;
    }
    if (n["max_obstacles"]) c.max_obstacles = static_cast<int>(r.integer(n["max_obstacles"], p + ".max_obstacles", 0, 100000));
    if (n["second_pass"]) s.second_pass = r.boolean(n["second_pass"], p + ".second_pass");
    if (n["reference_step"]) s.reference_step = r.positive(n["reference_step"], p + ".reference_step");
    if (n["fast_path"]) c.fast_path = r.boolean(n["fast_path"], p + ".fast_path");
  }

  void parse(const YAML::Node& root) {
    if (!root.IsDefined() || root.IsNull()) r.fail("", "the file is empty (a scenario is a mapping with at least agents, graph and duration)");
    if (!root.IsMap()) r.fail("", "expected a mapping of scenario keys at the top level, got " + Reader::describe(root) + " (is this a scenario file?)");
    r.keys(root, "", kTopKeys);
    if (root["name"]) s.name = r.text(root["name"], "name");
    if (root["seed"]) s.seed = static_cast<std::uint64_t>(r.integer(root["seed"], "seed", 0, std::numeric_limits<long long>::max()));
    if (root["dt"]) s.dt = r.positive(root["dt"], "dt");
    s.duration = r.positive(r.required(root, "", "duration"), "duration");
    agents(r.required(root, "", "agents"));
    graph(r.required(root, "", "graph"));
    if (root["obstacles"]) obstacles(root["obstacles"]);
    if (root["controller"]) controller(root["controller"]);
    s.controller.period = s.dt;
    if (const YAML::Node n = root["noise"]) {
      r.keys(n, "noise", {"position_stddev"});
      if (n["position_stddev"]) s.noise.position_stddev = r.non_negative(n["position_stddev"], "noise.position_stddev");
    }
    if (const YAML::Node n = root["success"]) {
      r.keys(n, "success", {"formation_tolerance", "stop_when_settled", "settle_steps", "settle_speed"});
      if (n["formation_tolerance"]) s.success.formation_tolerance = r.positive(n["formation_tolerance"], "success.formation_tolerance");
      if (n["stop_when_settled"]) s.success.stop_when_settled = r.boolean(n["stop_when_settled"], "success.stop_when_settled");
      if (n["settle_steps"]) s.success.settle_steps = static_cast<int>(r.integer(n["settle_steps"], "success.settle_steps", 1, 1000000));
      if (n["settle_speed"]) s.success.settle_speed = r.positive(n["settle_speed"], "success.settle_speed");
    }
    if (const YAML::Node n = root["dynamics"]) {
      if (!n.IsMap()) r.fail("dynamics", "expected a mapping {model: kinematic | mujoco, ...}, got " + Reader::describe(n));
      s.dynamics.model = r.choice(r.required(n, "dynamics", "model"), "dynamics.model", {"kinematic", "mujoco"});
      YAML::Node rest(YAML::NodeType::Map);
      for (const auto& kv : n)
        if (kv.first.Scalar() != "model") rest[kv.first.Scalar()] = kv.second;
      if (rest.size() > 0) {
        if (s.dynamics.model == "kinematic")
          r.fail("dynamics", "unknown key '" + rest.begin()->first.Scalar() + "' (the kinematic model has no options)");
        YAML::Emitter e;
        e << rest;
        s.dynamics.options_yaml = e.c_str();
      }
    }
    if (s.name.empty()) {
      const auto slash = r.file().find_last_of('/');
      s.name = r.file().substr(slash == std::string::npos ? 0 : slash + 1);
    }
    // Capacities follow the graph unless given: every neighbour fits.
    int max_in = 0;
    for (int i = 0; i < s.size(); ++i) max_in = std::max(max_in, static_cast<int>(s.adjacency.row(i).count()));
    if (!explicit_max_neighbours) s.controller.max_neighbours = std::max(s.controller.max_neighbours, max_in);
    if (!explicit_max_sensed) s.controller.max_sensed = std::max(s.controller.max_sensed, s.controller.max_neighbours);
  }
};

//! A computed distance for a message: 4 significant digits.
std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

}  // namespace

int spanning_tree_root(const Eigen::MatrixXi& adjacency) {
  const int n = static_cast<int>(adjacency.rows());
  for (int root = 0; root < n; ++root) {
    const auto seen = reached_from(adjacency, root);
    if (std::all_of(seen.begin(), seen.end(), [](char c) { return c != 0; })) return root;
  }
  return -1;
}

std::vector<std::string> validate_scenario(const Scenario& s) {
  const Reader r(s.source.empty() ? std::string("scenario") : s.source);
  std::vector<std::string> warnings;
  const auto& c = s.controller;
  const int n = s.size();
  if (n < 1) r.fail("agents", "there must be at least one quadcopter");
  if (!(s.dt > 0.0) || !std::isfinite(s.dt)) r.fail("dt", format_number(s.dt) + " must be finite and greater than 0");
  if (!(s.duration > 0.0) || !std::isfinite(s.duration))
    r.fail("duration", format_number(s.duration) + " must be finite and greater than 0");
  if (s.steps() < 1) r.fail("duration", format_number(s.duration) + " is shorter than one control period dt (" + format_number(s.dt) + ")");
  if (c.period != s.dt) r.fail("dt", "controller.period " + format_number(c.period) + " differs from dt " + format_number(s.dt));
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(s.agents[i].position[a]) || !std::isfinite(s.agents[i].displacement[a]))
        r.fail(Reader::index("agents", i), "position and displacement must be finite");
  if (s.adjacency.rows() != n || s.adjacency.cols() != n)
    r.fail("graph", "adjacency is " + std::to_string(s.adjacency.rows()) + " x " + std::to_string(s.adjacency.cols()) +
                        " but there are " + std::to_string(n) + " quadcopters");
  for (int i = 0; i < n; ++i)
    if (s.adjacency(i, i) != 0) r.fail("graph", "quadcopter " + std::to_string(i) + " receives from itself");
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
  for (size_t k = 0; k < s.obstacles.size(); ++k) {
    const auto& o = s.obstacles[k];
    const std::string p = Reader::index("obstacles", k);
    if (!std::isfinite(o.radius) || o.radius < 0.0) r.fail(p + ".radius", format_number(o.radius) + " must be finite and not negative");
  }
  // Named checks with the scenario's key paths before the controller's own validate().
  if (!(c.connectivity.max_distance > c.collision.safety_distance))
    r.fail("controller.connectivity.max_distance",
           format_number(c.connectivity.max_distance) + " must be greater than controller.collision.safety_distance (" +
               format_number(c.collision.safety_distance) + ")");
  if (c.control_horizon > c.prediction_horizon)
    r.fail("controller.control_horizon", std::to_string(c.control_horizon) + " must not exceed controller.prediction_horizon (" +
                                             std::to_string(c.prediction_horizon) + ")");
  if (c.first_penalized_step > c.prediction_horizon)
    r.fail("controller.first_penalized_step", std::to_string(c.first_penalized_step) +
                                                  " must not exceed controller.prediction_horizon (" +
                                                  std::to_string(c.prediction_horizon) + ")");
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    std::string m = e.what();
    if (m.rfind("controller.dt:", 0) == 0) m = "dt:" + m.substr(14);
    throw ScenarioError(r.file() + ": " + m);
  }
  int max_in = 0, worst = 0;
  for (int i = 0; i < n; ++i) {
    const int in = static_cast<int>(s.adjacency.row(i).count());
    if (in > max_in) {
      max_in = in;
      worst = i;
    }
  }
  if (max_in > c.max_neighbours)
    r.fail("controller.max_neighbours", std::to_string(c.max_neighbours) + " is less than the " + std::to_string(max_in) +
                                            " neighbours of quadcopter " + std::to_string(worst));
  if (!std::isfinite(s.noise.position_stddev) || s.noise.position_stddev < 0.0)
    r.fail("noise.position_stddev", format_number(s.noise.position_stddev) + " must be finite and not negative");
  if (!(s.success.formation_tolerance > 0.0) || !std::isfinite(s.success.formation_tolerance))
    r.fail("success.formation_tolerance", format_number(s.success.formation_tolerance) + " must be finite and greater than 0");
  if (!(s.reference_step > 0.0) || !std::isfinite(s.reference_step))
    r.fail("controller.reference_step", format_number(s.reference_step) + " must be finite and greater than 0");
  if (!plant_available(s.dynamics.model))
    r.fail("dynamics.model", s.dynamics.model + " is not available in this build");
  validate_dynamics(s);  // the model's own keys (dyn/: docs/scenario.md, dynamics)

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

Scenario parse_scenario(const std::string& text, const std::string& filename) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ScenarioError(filename + ": line " + std::to_string(e.mark.line + 1) + ", column " +
                        std::to_string(e.mark.column + 1) + ": not valid YAML: " + e.msg);
  }
  Parser p(filename);
  try {
    p.parse(root);
  } catch (const YAML::Exception& e) {  // e.g. a malformed node deep inside
    throw ScenarioError(filename + ": " + e.what());
  }
  validate_scenario(p.s);
  return p.s;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ScenarioError(path + ": cannot be opened");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_scenario(ss.str(), path);
}

// ---- writer --------------------------------------------------------------------------------

namespace {

struct Num {
  double v;
};
YAML::Emitter& operator<<(YAML::Emitter& e, Num n) { return e << format_number(n.v); }

void vec(YAML::Emitter& e, const Eigen::VectorXd& v) {
  e << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < v.size(); ++i) e << Num{v[i]};
  e << YAML::EndSeq;
}

}  // namespace

std::string write_scenario(const Scenario& s) {
  const auto& c = s.controller;
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << YAML::DoubleQuoted << s.name;
  e << YAML::Key << "seed" << YAML::Value << s.seed;
  e << YAML::Key << "dt" << YAML::Value << Num{s.dt};
  e << YAML::Key << "duration" << YAML::Value << Num{s.duration};
  e << YAML::Key << "agents" << YAML::Value << YAML::BeginSeq;
  for (const auto& a : s.agents) {
    e << YAML::Flow << YAML::BeginMap;
    e << YAML::Key << "position" << YAML::Value;
    vec(e, a.position);
    e << YAML::Key << "displacement" << YAML::Value;
    vec(e, a.displacement);
    if (!a.controlled) e << YAML::Key << "controlled" << YAML::Value << false;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "graph" << YAML::Value << YAML::BeginMap << YAML::Key << "adjacency" << YAML::Value << YAML::BeginSeq;
  for (int i = 0; i < s.adjacency.rows(); ++i) {
    e << YAML::Flow << YAML::BeginSeq;
    for (int j = 0; j < s.adjacency.cols(); ++j) e << s.adjacency(i, j);
    e << YAML::EndSeq;
  }
  e << YAML::EndSeq << YAML::EndMap;
  e << YAML::Key << "obstacles" << YAML::Value << YAML::BeginSeq;
  for (const auto& o : s.obstacles) {
    e << YAML::Flow << YAML::BeginMap;
    switch (o.type) {
      case Obstacle::Type::kSphere:
        e << YAML::Key << "type" << YAML::Value << "sphere" << YAML::Key << "center" << YAML::Value;
        vec(e, o.center);
        e << YAML::Key << "radius" << YAML::Value << Num{o.radius};
        break;
      case Obstacle::Type::kCylinder:
        e << YAML::Key << "type" << YAML::Value << "cylinder" << YAML::Key << "center" << YAML::Value;
        vec(e, o.center.head<2>());
        e << YAML::Key << "radius" << YAML::Value << Num{o.radius};
        break;
      case Obstacle::Type::kBox:
        e << YAML::Key << "type" << YAML::Value << "box" << YAML::Key << "min" << YAML::Value;
        vec(e, o.min);
        e << YAML::Key << "max" << YAML::Value;
        vec(e, o.max);
        break;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;

  e << YAML::Key << "controller" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "formulation" << YAML::Value << to_string(c.formulation);
  e << YAML::Key << "architecture" << YAML::Value << to_string(c.architecture);
  e << YAML::Key << "neighbour_prediction" << YAML::Value << to_string(c.neighbour_prediction);
  e << YAML::Key << "reference" << YAML::Value << to_string(c.reference);
  e << YAML::Key << "prediction_horizon" << YAML::Value << c.prediction_horizon;
  e << YAML::Key << "control_horizon" << YAML::Value << c.control_horizon;
  e << YAML::Key << "first_penalized_step" << YAML::Value << c.first_penalized_step;
  e << YAML::Key << "consensus_weight" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "min" << YAML::Value
    << Num{c.consensus_weight.min} << YAML::Key << "max" << YAML::Value << Num{c.consensus_weight.max} << YAML::Key
    << "error_threshold" << YAML::Value << Num{c.consensus_weight.error_threshold} << YAML::EndMap;
  e << YAML::Key << "control_weight" << YAML::Value << Num{c.control_weight};
  // velocity_limit is one [min, max] for every axis in the file format.
  e << YAML::Key << "velocity_limit" << YAML::Value << YAML::Flow << YAML::BeginSeq << Num{c.velocity_min.x()}
    << Num{c.velocity_max.x()} << YAML::EndSeq;
  if (c.rate_limited())
    e << YAML::Key << "acceleration_limit" << YAML::Value << YAML::Flow << YAML::BeginSeq << Num{c.acceleration_min.x()}
      << Num{c.acceleration_max.x()} << YAML::EndSeq;
  const auto& col = c.collision;
  e << YAML::Key << "collision" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "constraints" << YAML::Value << to_string(col.constraints);
  e << YAML::Key << "safety_distance" << YAML::Value << Num{col.safety_distance};
  e << YAML::Key << "gain" << YAML::Value << Num{col.gain};
  e << YAML::Key << "plane" << YAML::Value << to_string(col.plane);
  e << YAML::Key << "sensing_radius" << YAML::Value << Num{col.sensing_radius};
  e << YAML::Key << "form" << YAML::Value << to_string(col.form);
  e << YAML::Key << "soft_range" << YAML::Value << Num{col.soft_range};
  e << YAML::Key << "margin" << YAML::Value << Num{col.margin};
  e << YAML::EndMap;
  const auto& con = c.connectivity;
  e << YAML::Key << "connectivity" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "constraints" << YAML::Value << to_string(con.constraints);
  e << YAML::Key << "max_distance" << YAML::Value << Num{con.max_distance};
  e << YAML::Key << "gain" << YAML::Value << Num{con.gain};
  e << YAML::Key << "form" << YAML::Value << to_string(con.form);
  e << YAML::Key << "soft_range" << YAML::Value << Num{con.soft_range};
  e << YAML::EndMap;
  e << YAML::Key << "workspace" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << c.workspace.enabled;
  e << YAML::Key << "min" << YAML::Value;
  vec(e, c.workspace.min);
  e << YAML::Key << "max" << YAML::Value;
  vec(e, c.workspace.max);
  e << YAML::EndMap;
  e << YAML::Key << "deadlock" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << c.deadlock.enabled;
  e << YAML::Key << "shift" << YAML::Value << Num{c.deadlock.shift};
  e << YAML::Key << "activation_range" << YAML::Value << Num{c.deadlock.activation_range};
  e << YAML::Key << "error_threshold" << YAML::Value << Num{c.deadlock.error_threshold};
  e << YAML::EndMap;
  e << YAML::Key << "max_neighbours" << YAML::Value << c.max_neighbours;
  e << YAML::Key << "max_sensed" << YAML::Value << c.max_sensed;
  e << YAML::Key << "max_obstacles" << YAML::Value << c.max_obstacles;
  e << YAML::Key << "second_pass" << YAML::Value << s.second_pass;
  e << YAML::Key << "reference_step" << YAML::Value << Num{s.reference_step};
  e << YAML::Key << "fast_path" << YAML::Value << c.fast_path;
  e << YAML::EndMap;

  e << YAML::Key << "noise" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "position_stddev"
    << YAML::Value << Num{s.noise.position_stddev} << YAML::EndMap;
  e << YAML::Key << "success" << YAML::Value << YAML::Flow << YAML::BeginMap;
  e << YAML::Key << "formation_tolerance" << YAML::Value << Num{s.success.formation_tolerance};
  e << YAML::Key << "stop_when_settled" << YAML::Value << s.success.stop_when_settled;
  e << YAML::Key << "settle_steps" << YAML::Value << s.success.settle_steps;
  e << YAML::Key << "settle_speed" << YAML::Value << Num{s.success.settle_speed};
  e << YAML::EndMap;
  e << YAML::Key << "dynamics" << YAML::Value << YAML::BeginMap << YAML::Key << "model" << YAML::Value << s.dynamics.model;
  if (!s.dynamics.options_yaml.empty()) {
    const YAML::Node opts = YAML::Load(s.dynamics.options_yaml);
    for (const auto& kv : opts) e << YAML::Key << kv.first << YAML::Value << kv.second;
  }
  e << YAML::EndMap;
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace fmpc::sim
