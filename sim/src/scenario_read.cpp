// Scenario files in: the mappings are walked along scenario_keys(), each value read and checked
// where it enters ("file: key.path: problem"); the lists and the graph have readers of their own.
#include <fmpc/sim/plant.hpp>

#include "scenario_io.hpp"

#include <algorithm>
#include <set>

namespace fmpc::sim::detail {

namespace {

std::vector<std::string> choice_names(const fields::Info& info) {
  return {info.choices.begin(), info.choices.end()};
}

//! The keys of one flat mapping of `fields` (agents[i]); every value checked as it enters.
template <class S>
void read_item(const Reader& r, const YAML::Node& n, const std::string& path, std::span<const fields::Field<S>> fields,
               S& object) {
  std::vector<std::string> known;
  for (const auto& f : fields) known.emplace_back(f.info.key);
  r.keys(n, path, known);
  for (const auto& f : fields) {
    const std::string p = Reader::key(path, std::string(f.info.key));
    const YAML::Node v = n[std::string(f.info.key)];
    if (f.info.has(fields::kRequired)) {
      read_value(r, r.required(n, path, std::string(f.info.key)), p, f.info, f.ref(object));
    } else if (v.IsDefined()) {
      read_value(r, v, p, f.info, f.ref(object));
    }
  }
}

struct Parser {
  Reader r;
  Scenario s;
  std::set<std::string, std::less<>> given;  //!< full paths of the keys the file gives
  //! Only some keys are given (with_keys): none is required, the others keep their values.
  bool partial = false;

  explicit Parser(const std::string& file) : r(file) { s.source = file; }
  Parser(const std::string& file, Scenario base) : r(file), s(std::move(base)), partial(true) {}

  //! The mapping at `path` ("" the top level): its keys along scenario_keys().
  void mapping(const YAML::Node& n, const std::string& path) {
    std::vector<const ScenarioKey*> children;
    for (const ScenarioKey& k : scenario_keys())
      if (k.parent() == path) children.push_back(&k);
    std::vector<std::string> known;
    for (const ScenarioKey* k : children) known.emplace_back(k->name());
    r.keys(n, path, known);
    // kFirst keys before the others (formulation sets the defaults its siblings then override).
    std::stable_partition(children.begin(), children.end(), [](const ScenarioKey* k) { return k->info->has(fields::kFirst); });
    for (const ScenarioKey* k : children)
      if (k->info->has(fields::kOnWhenGiven)) *std::get<bool*>(k->ref(s)) = true;
    for (const ScenarioKey* k : children) {
      if (!k->active(s)) continue;  // workspace.min while the workspace is off
      const YAML::Node v = n[std::string(k->name())];
      if (!v.IsDefined() || (v.IsNull() && k->info->has(fields::kRequired))) {
        if (k->info->has(fields::kRequired) && !partial) r.fail(k->path, "required key is missing");
        continue;
      }
      given.insert(k->path);
      key(*k, v);
    }
  }

  void key(const ScenarioKey& k, const YAML::Node& v) {
    if (k.path == "agents") return agents(v);
    if (k.path == "graph") return graph(v);
    if (k.path == "obstacles") return obstacles(v);
    if (k.path == "dynamics") return dynamics(v);
    if (k.path == "mission") s.mission.enabled = true;
    if (k.path == "mission.leader") s.mission.has_leader = true;
    if (k.path == "mission.leader.informed") return informed(v);
    if (k.path == "mission.events") return events(v);
    if (v.IsNull() && (k.path == "mission" || k.path == "mission.leader")) return;  // `leader:` with every default
    if (k.info->kind == fields::Kind::kMapping) {
      if (v.IsScalar() && k.info->has(fields::kScalarForm)) return scalar_form(k, v);
      return mapping(v, k.path);
    }
    read_value(r, v, k.path, *k.info, k.ref(s));
    k.on_set(s);
  }

  //! A number for a whole mapping (consensus_weight: 10): every required key of it takes it.
  void scalar_form(const ScenarioKey& m, const YAML::Node& v) {
    for (const ScenarioKey& k : scenario_keys())
      if (k.parent() == m.path && k.info->has(fields::kRequired)) {
        read_value(r, v, m.path, *k.info, k.ref(s));
        k.on_set(s);
      }
  }

  void agents(const YAML::Node& n) {
    if (!n.IsSequence() || n.size() == 0) r.fail("agents", "expected a non-empty list of quadcopters, got " + Reader::describe(n));
    s.agents.clear();  // a list given replaces the whole (with_keys)
    for (size_t i = 0; i < n.size(); ++i) read_item(r, n[i], Reader::index("agents", i), agent_fields(), s.agents.emplace_back());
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
    s.obstacles.clear();  // a list given replaces the whole (with_keys)
    if (n.IsNull()) return;
    if (!n.IsSequence()) r.fail("obstacles", "expected a list, got " + Reader::describe(n));
    const auto& type = obstacle_field("type");
    for (size_t k = 0; k < n.size(); ++k) {
      const std::string p = Reader::index("obstacles", k);
      if (!n[k].IsMap()) r.fail(p, "expected a mapping, got " + Reader::describe(n[k]));
      Obstacle& o = s.obstacles.emplace_back();
      read_value(r, r.required(n[k], p, "type"), p + ".type", type.info, type.ref(o));
      // The keys of each type (all required): the centre is [x, y] for a cylinder.
      const bool round = o.type != Obstacle::Type::kBox;
      r.keys(n[k], p, round ? std::vector<std::string>{"type", "center", "radius"} : std::vector<std::string>{"type", "min", "max"});
      auto read = [&](std::string_view key, int size) {
        const auto& f = obstacle_field(key);
        fields::Info info = f.info;
        info.size = size;
        read_value(r, r.required(n[k], p, std::string(key)), Reader::key(p, std::string(key)), info, f.ref(o));
      };
      if (round) {
        read("center", o.type == Obstacle::Type::kCylinder ? 2 : 3);
        read("radius", 3);
      } else {
        read("min", 3);
        read("max", 3);
        for (int a = 0; a < 3; ++a)
          if (!(o.min[a] <= o.max[a]))
            r.fail(p + ".min", "[" + std::to_string(a) + "] " + format_number(o.min[a]) + " must not exceed max[" +
                                   std::to_string(a) + "] " + format_number(o.max[a]));
      }
    }
  }

  //! mission.leader.informed: `all` or a list of distinct quadcopter ids.
  void informed(const YAML::Node& n) {
    const std::string p = "mission.leader.informed";
    LeaderSpec& l = s.mission.leader;
    if (n.IsScalar()) {
      r.choice(n, p, {"all"});
      l.informed_all = true;
      return;
    }
    if (!n.IsSequence() || n.size() == 0) r.fail(p, "expected `all` or a non-empty list of quadcopter ids, got " + Reader::describe(n));
    l.informed_all = false;
    for (size_t k = 0; k < n.size(); ++k) {
      const std::string at = Reader::index(p, k);
      if (s.size() == 0) r.fail(at, "no quadcopter to inform (agents is empty)");
      const int id = index_in_range(n[k], at);
      if (std::find(l.informed.begin(), l.informed.end(), id) != l.informed.end())
        r.fail(at, "quadcopter " + std::to_string(id) + " is listed twice");
      l.informed.push_back(id);
    }
  }

  //! A list of [x, y, z] points (waypoints, formation), at least one.
  std::vector<Eigen::Vector3d> points(const YAML::Node& n, const std::string& p, const char* what) {
    if (!n.IsSequence() || n.size() == 0) r.fail(p, std::string("expected a non-empty list of ") + what + ", got " + Reader::describe(n));
    std::vector<Eigen::Vector3d> out;
    for (size_t k = 0; k < n.size(); ++k) out.push_back(r.vec3(n[k], Reader::index(p, k)));
    return out;
  }

  //! mission.events: each `at` and exactly one of goal, waypoints, formation (assign with a formation).
  void events(const YAML::Node& n) {
    if (n.IsNull()) return;
    if (!n.IsSequence()) r.fail("mission.events", "expected a list of events, got " + Reader::describe(n));
    const auto field = [](std::string_view key) -> const fields::Field<MissionEvent>& {
      for (const auto& f : event_fields())
        if (f.info.key == key) return f;
      throw std::logic_error("no event key " + std::string(key));
    };
    for (size_t k = 0; k < n.size(); ++k) {
      const std::string p = Reader::index("mission.events", k);
      if (!n[k].IsMap()) r.fail(p, "expected a mapping {at: T, goal | waypoints | formation: ...}, got " + Reader::describe(n[k]));
      std::vector<std::string> known;
      for (const auto& f : event_fields()) known.emplace_back(f.info.key);
      r.keys(n[k], p, known);
      MissionEvent& e = s.mission.events.emplace_back();
      const auto& at = field("at");
      read_value(r, r.required(n[k], p, "at"), p + ".at", at.info, at.ref(e));
      const int kinds = static_cast<int>(n[k]["goal"].IsDefined()) + static_cast<int>(n[k]["waypoints"].IsDefined()) +
                        static_cast<int>(n[k]["formation"].IsDefined());
      if (kinds != 1) r.fail(p, "give exactly one of goal, waypoints or formation (got " + std::to_string(kinds) + ")");
      if (n[k]["goal"].IsDefined()) {
        e.kind = MissionEvent::Kind::kGoal;
        e.points = {r.vec3(n[k]["goal"], p + ".goal")};
      } else if (n[k]["waypoints"].IsDefined()) {
        e.kind = MissionEvent::Kind::kWaypoints;
        e.points = points(n[k]["waypoints"], p + ".waypoints", "[x, y, z] waypoints");
      } else {
        e.kind = MissionEvent::Kind::kFormation;
        e.formation = points(n[k]["formation"], p + ".formation", "[dx, dy, dz] displacements");
      }
      if (n[k]["assign"].IsDefined()) {
        if (e.kind != MissionEvent::Kind::kFormation) r.fail(p + ".assign", "belongs to a formation event");
        const auto& assign = field("assign");
        read_value(r, n[k]["assign"], p + ".assign", assign.info, assign.ref(e));
      }
    }
  }

  void dynamics(const YAML::Node& n) {
    if (!n.IsMap()) r.fail("dynamics", "expected a mapping {model: kinematic | mujoco, ...}, got " + Reader::describe(n));
    const ScenarioKey& model = *find_scenario_key("dynamics.model");
    read_value(r, r.required(n, "dynamics", "model"), model.path, *model.info, model.ref(s));
    s.dynamics.options_yaml.clear();
    if (!plant_available(s.dynamics.model)) r.fail("dynamics.model", s.dynamics.model + " is not available in this build");
    // The model's own keys (dyn/: docs/scenario.md, dynamics (mujoco)), read by its plant.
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

  void parse(const YAML::Node& root) {
    if (!root.IsDefined() || root.IsNull()) r.fail("", "the file is empty (a scenario is a mapping with at least agents, graph and duration)");
    if (!root.IsMap()) r.fail("", "expected a mapping of scenario keys at the top level, got " + Reader::describe(root) + " (is this a scenario file?)");
    mapping(root, "");
    // Defaults that follow from other keys (docs/scenario.md: the name, the capacities).
    if (s.name.empty()) {
      const auto slash = r.file().find_last_of('/');
      s.name = r.file().substr(slash == std::string::npos ? 0 : slash + 1);
    }
    // Capacities follow the graph unless given: every neighbour fits.
    int max_in = 0;
    for (int i = 0; i < s.size(); ++i) max_in = std::max(max_in, static_cast<int>(s.adjacency.row(i).count()));
    if (!given.contains("controller.max_neighbours")) s.controller.max_neighbours = std::max(s.controller.max_neighbours, max_in);
    if (!given.contains("controller.max_sensed")) s.controller.max_sensed = std::max(s.controller.max_sensed, s.controller.max_neighbours);
    if (s.mission.has_leader && !given.contains("mission.leader.position")) s.mission.leader.position = default_leader_position(s);
  }
};

}  // namespace

void read_value(const Reader& r, const YAML::Node& n, const std::string& path, const fields::Info& info, const fields::Ref& member) {
  using fields::Kind;
  auto in_range = [&](double v, const fields::Range& range, const std::string& at) {
    if (const std::string p = range.problem(v); !p.empty()) r.fail(at, format_number(v) + " " + p);
  };
  switch (info.kind) {
    case Kind::kNumber: {
      const double v = r.number(n, path, info.range.infinite);
      in_range(v, info.range, path);
      *std::get<double*>(member) = v;
      return;
    }
    case Kind::kInteger: {
      const fields::IntRef& m = std::get<fields::IntRef>(member);
      m.set(m.member, r.integer(n, path, info.ints.lo, info.ints.hi));
      return;
    }
    case Kind::kFlag:
      *std::get<bool*>(member) = r.boolean(n, path);
      return;
    case Kind::kChoice: {
      const std::vector<std::string> names = choice_names(info);
      const std::string c = r.choice(n, path, names);
      if (auto* text = std::get_if<std::string*>(&member)) {
        **text = c;
      } else {
        const fields::IntRef& m = std::get<fields::IntRef>(member);
        m.set(m.member, std::find(names.begin(), names.end(), c) - names.begin());
      }
      return;
    }
    case Kind::kText:
      *std::get<std::string*>(member) = r.text(n, path);
      return;
    case Kind::kVector: {
      const Eigen::VectorXd v = r.vector(n, path, info.size);
      for (int a = 0; a < info.size; ++a) in_range(v[a], info.range, Reader::index(path, static_cast<size_t>(a)));
      std::get<Eigen::Vector3d*>(member)->head(info.size) = v;
      return;
    }
    case Kind::kBounds: {
      // [min, max] for every axis, or a for [-a, a].
      const fields::BoundsRef& b = std::get<fields::BoundsRef>(member);
      double lo = 0.0, hi = 0.0;
      if (n.IsSequence()) {
        const Eigen::VectorXd v = r.vector(n, path, 2);
        lo = v[0];
        hi = v[1];
        if (const fields::BoundsProblem p = fields::bounds_problem(info, lo, hi); p.end != nullptr)
          r.fail(path, std::string(p.end) + " " + format_number(p.value) + " " + p.problem);
      } else {
        hi = r.number(n, path);
        in_range(hi, info.range, path);
        lo = -hi;
      }
      b.min->setConstant(lo);
      b.max->setConstant(hi);
      return;
    }
    case Kind::kMapping:
    case Kind::kList:
    case Kind::kShape:
      break;
  }
  r.fail(path, "is a group of keys, not a value");
}

Scenario read_scenario(const YAML::Node& root, const std::string& file) {
  Parser p(file);
  p.parse(root);
  return std::move(p.s);
}

}  // namespace fmpc::sim::detail

namespace fmpc::sim {

Scenario with_keys(Scenario scenario, std::span<const std::pair<std::string, std::string>> values, const std::string& source) {
  const detail::Reader r(source);
  // The values as one mapping, as a file holding only them would give it.
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& [path, text] : values) {
    YAML::Node value;
    try {
      value = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      r.fail(path, "not a valid value: " + e.msg);
    }
    YAML::Node node = root;
    size_t begin = 0;
    for (;;) {
      const size_t dot = path.find('.', begin);
      const std::string part = path.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin);
      if (part.empty()) r.fail(path, "is not a key path (keys joined by '.')");
      if (dot == std::string::npos) {
        if (node[part].IsDefined()) r.fail(path, "is given twice");
        node[part] = value;
        break;
      }
      if (!node[part].IsDefined()) node[part] = YAML::Node(YAML::NodeType::Map);
      if (!node[part].IsMap()) r.fail(path, "is given twice (its mapping " + path.substr(0, dot) + " is given as a value)");
      node.reset(node[part]);  // reset: rebinds the handle (operator= would assign the node)
      begin = dot + 1;
    }
  }
  detail::Parser p(source, std::move(scenario));
  try {
    p.mapping(root, "");
  } catch (const YAML::Exception& e) {
    throw ScenarioError(source + ": " + e.what());
  }
  return std::move(p.s);
}

}  // namespace fmpc::sim
