// Scenario files out: every key of scenario_keys() with its resolved value, readable back by
// parse_scenario (the lists and the graph have writers of their own).
#include "scenario_io.hpp"

#include <yaml-cpp/yaml.h>

namespace fmpc::sim {

namespace detail {

std::string choice_name(const fields::Info& info, const fields::Ref& member) {
  if (const auto* text = std::get_if<std::string*>(&member)) return **text;
  const fields::IntRef& m = std::get<fields::IntRef>(member);
  const long long i = m.get(m.member);
  return i >= 0 && i < static_cast<long long>(info.choices.size()) ? std::string(info.choices[static_cast<size_t>(i)]) : "?";
}

}  // namespace detail

namespace {

using detail::format_number;

struct Num {
  double v;
};
YAML::Emitter& operator<<(YAML::Emitter& e, Num n) { return e << format_number(n.v); }

void vec(YAML::Emitter& e, const Eigen::Vector3d& v, int size) {
  e << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < size; ++i) e << Num{v[i]};
  e << YAML::EndSeq;
}

//! A kBounds key that is off (every end infinite: acceleration_limit by default) is not written.
bool off(const fields::Info& info, const fields::Ref& member) {
  if (!info.has(fields::kOffWhenInfinite)) return false;
  const fields::BoundsRef& b = std::get<fields::BoundsRef>(member);
  return !b.min->array().isFinite().any() && !b.max->array().isFinite().any();
}

void write_value(YAML::Emitter& e, const fields::Info& info, const fields::Ref& member) {
  using fields::Kind;
  switch (info.kind) {
    case Kind::kNumber: e << Num{*std::get<double*>(member)}; return;
    case Kind::kInteger: {
      const fields::IntRef& m = std::get<fields::IntRef>(member);
      e << m.get(m.member);
      return;
    }
    case Kind::kFlag: e << *std::get<bool*>(member); return;
    case Kind::kChoice: e << detail::choice_name(info, member); return;
    case Kind::kText: e << YAML::DoubleQuoted << *std::get<std::string*>(member); return;
    case Kind::kVector: vec(e, *std::get<Eigen::Vector3d*>(member), info.size); return;
    case Kind::kBounds: {
      // One [min, max] for every axis in the file format (x's).
      const fields::BoundsRef& b = std::get<fields::BoundsRef>(member);
      e << YAML::Flow << YAML::BeginSeq << Num{b.min->x()} << Num{b.max->x()} << YAML::EndSeq;
      return;
    }
    case Kind::kMapping:
    case Kind::kList:
    case Kind::kShape: return;
  }
}

//! The keys of one list item in `fields` order; flags only where they differ from the default.
template <class S>
void write_item(YAML::Emitter& e, std::span<const fields::Field<S>> fields, const S& object) {
  const S defaults{};
  e << YAML::Flow << YAML::BeginMap;
  for (const auto& f : fields) {
    const fields::Ref m = f.member(object);
    if (f.info.kind == fields::Kind::kFlag && *std::get<bool*>(m) == *std::get<bool*>(f.member(defaults))) continue;
    e << YAML::Key << std::string(f.info.key) << YAML::Value;
    write_value(e, f.info, m);
  }
  e << YAML::EndMap;
}

void write_graph(YAML::Emitter& e, const Scenario& s) {
  e << YAML::BeginMap << YAML::Key << "adjacency" << YAML::Value << YAML::BeginSeq;
  for (int i = 0; i < s.adjacency.rows(); ++i) {
    e << YAML::Flow << YAML::BeginSeq;
    for (int j = 0; j < s.adjacency.cols(); ++j) e << s.adjacency(i, j);
    e << YAML::EndSeq;
  }
  e << YAML::EndSeq << YAML::EndMap;
}

void write_obstacles(YAML::Emitter& e, const Scenario& s) {
  e << YAML::BeginSeq;
  for (const auto& o : s.obstacles) {
    e << YAML::Flow << YAML::BeginMap;
    const auto& type = detail::obstacle_field("type");
    e << YAML::Key << "type" << YAML::Value << detail::choice_name(type.info, type.member(o));
    if (o.type == Obstacle::Type::kBox) {
      e << YAML::Key << "min" << YAML::Value;
      vec(e, o.min, 3);
      e << YAML::Key << "max" << YAML::Value;
      vec(e, o.max, 3);
    } else {
      e << YAML::Key << "center" << YAML::Value;
      vec(e, o.center, o.type == Obstacle::Type::kCylinder ? 2 : 3);
      e << YAML::Key << "radius" << YAML::Value << Num{o.radius};
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
}

void write_dynamics(YAML::Emitter& e, const Scenario& s) {
  e << YAML::BeginMap << YAML::Key << "model" << YAML::Value << s.dynamics.model;
  if (!s.dynamics.options_yaml.empty()) {
    const YAML::Node opts = YAML::Load(s.dynamics.options_yaml);
    for (const auto& kv : opts) e << YAML::Key << kv.first << YAML::Value << kv.second;
  }
  e << YAML::EndMap;
}

void write_points(YAML::Emitter& e, const std::vector<Eigen::Vector3d>& points) {
  e << YAML::Flow << YAML::BeginSeq;
  for (const auto& p : points) vec(e, p, 3);
  e << YAML::EndSeq;
}

void write_events(YAML::Emitter& e, const Scenario& s) {
  e << YAML::BeginSeq;
  for (const MissionEvent& ev : s.mission.events) {
    e << YAML::Flow << YAML::BeginMap << YAML::Key << "at" << YAML::Value << Num{ev.at};
    if (ev.kind == MissionEvent::Kind::kGoal) {
      e << YAML::Key << "goal" << YAML::Value;
      vec(e, ev.points.empty() ? Eigen::Vector3d::Zero() : ev.points.front(), 3);
    } else if (ev.kind == MissionEvent::Kind::kWaypoints) {
      e << YAML::Key << "waypoints" << YAML::Value;
      write_points(e, ev.points);
    } else {
      e << YAML::Key << "formation" << YAML::Value;
      write_points(e, ev.formation);
      e << YAML::Key << "assign" << YAML::Value << (ev.assign == MissionEvent::Assign::kOptimal ? "optimal" : "keep");
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
}

void write_informed(YAML::Emitter& e, const Scenario& s) {
  if (s.mission.leader.informed_all) {
    e << "all";
    return;
  }
  e << YAML::Flow << YAML::BeginSeq;
  for (int i : s.mission.leader.informed) e << i;
  e << YAML::EndSeq;
}

//! Keys of a part the scenario does not have: no mission (issue 14), or a mission without a leader.
bool absent(const ScenarioKey& k, const Scenario& s) {
  if (!k.path.starts_with("mission")) return false;
  return !s.mission.enabled || (k.path.starts_with("mission.leader") && !s.mission.has_leader);
}

//! The mapping at `path` ("" the top level), its keys in scenario_keys() order.
void write_mapping(YAML::Emitter& e, const std::string& path, const Scenario& s) {
  e << YAML::BeginMap;
  for (const ScenarioKey& k : scenario_keys()) {
    if (k.parent() != path) continue;
    if (k.has_member() && off(*k.info, k.member(s))) continue;
    if (absent(k, s)) continue;
    e << YAML::Key << std::string(k.name()) << YAML::Value;
    if (k.path == "mission.events") {
      write_events(e, s);
    } else if (k.path == "mission.leader.informed") {
      write_informed(e, s);
    } else if (k.path == "agents") {
      e << YAML::BeginSeq;
      for (const auto& a : s.agents) write_item(e, agent_fields(), a);
      e << YAML::EndSeq;
    } else if (k.path == "graph") {
      write_graph(e, s);
    } else if (k.path == "obstacles") {
      write_obstacles(e, s);
    } else if (k.path == "dynamics") {
      write_dynamics(e, s);
    } else if (k.info->kind == fields::Kind::kMapping) {
      if (!k.info->has(fields::kBlock)) e << YAML::Flow;
      write_mapping(e, k.path, s);
    } else {
      write_value(e, *k.info, k.member(s));
    }
  }
  e << YAML::EndMap;
}

}  // namespace

std::string detail::value_text(const fields::Info& info, const fields::Ref& member) {
  YAML::Emitter e;
  e << YAML::Flow;
  write_value(e, info, member);
  std::string t = e.c_str();
  if (info.kind == fields::Kind::kText && t.size() >= 2 && t.front() == '"') t = t.substr(1, t.size() - 2);
  return t;
}

std::string write_scenario(const Scenario& s) {
  YAML::Emitter e;
  write_mapping(e, "", s);
  return std::string(e.c_str()) + "\n";
}

}  // namespace fmpc::sim
