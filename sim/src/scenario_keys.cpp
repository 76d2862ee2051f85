// The scenario's own keys (the controller's are controller_fields(), mpc/src/settings.cpp) and
// the key tables of docs/scenario.md made from them.
#include <fmpc/sim/scenario_keys.hpp>

#include "scenario_io.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace fmpc::sim {

namespace {

using fields::Field;
using fields::Kind;
namespace F = fields;

constexpr std::string_view kModels[] = {"kinematic", "mujoco"};
constexpr std::string_view kObstacleTypes[] = {"sphere", "cylinder", "box"};  // Obstacle::Type order
constexpr std::string_view kAssignRules[] = {"keep", "optimal"};              // MissionEvent::Assign order

bool has_leader(const Scenario& s) { return s.mission.has_leader; }

#define FMPC_KEY(m) .key = #m, .member = #m
#define FMPC_REF(T, m) .ref = [](T & s) { return fields::ref(s.m); }

// Top level, noise, success, dynamics, and the two controller.* keys that are the simulator's.
const Field<Scenario> kScenarioFields[] = {
    {.info = {FMPC_KEY(name), .kind = Kind::kText, .doc = "free text", .default_text = "the file name"}, FMPC_REF(Scenario, name)},
    {.info = {FMPC_KEY(seed), .kind = Kind::kInteger, .doc = "noise seed (`fmpc run --seed` overrides it)",
              .ints = {0, std::numeric_limits<long long>::max()}},
     FMPC_REF(Scenario, seed)},
    // The control period: described by the controller's entry (controller_field("dt"), kTopLevel);
    // the reader sets Scenario::dt and ControllerSettings::period together.
    {.info = {FMPC_KEY(dt)}, FMPC_REF(Scenario, dt), .on_set = [](Scenario& s) { s.controller.period = s.dt; }},
    {.info = {FMPC_KEY(duration), .kind = Kind::kNumber, .unit = "s",
              .doc = "simulated time; the run takes round(duration / dt) steps after step 0", .flags = F::kRequired,
              .range = F::kPositive},
     FMPC_REF(Scenario, duration)},
    {.info = {FMPC_KEY(agents), .kind = Kind::kList, .doc = "one entry per quadcopter (below); the list index is its id",
              .flags = F::kRequired}},
    {.info = {.key = "graph", .member = "adjacency", .kind = Kind::kShape,
              .doc = "communication graph: `complete`, `{edges: [[i, j], ...]}` or `{adjacency: [[...], ...]}` (below)",
              .flags = F::kRequired}},
    {.info = {FMPC_KEY(obstacles), .kind = Kind::kList, .doc = "static convex obstacles (below)", .default_text = "[]"}},
    {.info = {FMPC_KEY(controller), .kind = Kind::kMapping, .doc = "the controller's settings (next table)",
              .flags = F::kBlock}},
    {.info = {.key = "controller.second_pass", .member = "second_pass", .kind = Kind::kFlag,
              .doc = "re-broadcast the plans and solve again each step (docs/simulation.md)", .flags = F::kExtra},
     FMPC_REF(Scenario, second_pass)},
    {.info = {.key = "controller.reference_step", .member = "reference_step", .kind = Kind::kNumber, .unit = "s",
              .doc = "Euler step T_r of the predefined reference (Eq. 33)", .flags = F::kExtra, .range = F::kPositive},
     FMPC_REF(Scenario, reference_step)},
    {.info = {FMPC_KEY(noise), .kind = Kind::kMapping, .doc = "measurement noise"}},
    {.info = {FMPC_KEY(noise.position_stddev), .kind = Kind::kNumber, .unit = "m",
              .doc = "Gaussian noise on the neighbours' communicated (and sensed) positions", .range = F::kNonNegative},
     FMPC_REF(Scenario, noise.position_stddev)},
    {.info = {FMPC_KEY(network), .kind = Kind::kMapping,
              .doc = "message loss and delay in the simulator (sensing is not affected); docs/simulation.md", .flags = F::kExtra}},
    {.info = {FMPC_KEY(network.drop), .kind = Kind::kNumber,
              .doc = "probability that one message from j to i is lost, independently per receiver, sender and step",
              .flags = F::kExtra, .range = {0.0, 1.0, false, true}},
     FMPC_REF(Scenario, network.drop)},
    {.info = {FMPC_KEY(network.delay), .kind = Kind::kNumber, .unit = "s",
              .doc = "each message that is not lost arrives this late, rounded up to whole periods", .flags = F::kExtra,
              .range = {0.0, 60.0}},
     FMPC_REF(Scenario, network.delay)},
    {.info = {FMPC_KEY(network.seed), .kind = Kind::kInteger, .doc = "seed of the loss pattern", .flags = F::kExtra,
              .ints = {0, std::numeric_limits<long long>::max()}},
     FMPC_REF(Scenario, network.seed)},
    {.info = {FMPC_KEY(success), .kind = Kind::kMapping, .doc = "when a run counts as a success, and when it stops"}},
    {.info = {FMPC_KEY(success.formation_tolerance), .kind = Kind::kNumber, .unit = "m",
              .doc = "formation error counted as converged", .range = F::kPositive},
     FMPC_REF(Scenario, success.formation_tolerance)},
    {.info = {FMPC_KEY(success.stop_when_settled), .kind = Kind::kFlag,
              .doc = "stop once converged and settled (experiments set it)", .flags = F::kExtra},
     FMPC_REF(Scenario, success.stop_when_settled)},
    {.info = {FMPC_KEY(success.settle_steps), .kind = Kind::kInteger,
              .doc = "consecutive converged steps with every command component <= settle_speed", .flags = F::kExtra,
              .ints = {1, 1000000}},
     FMPC_REF(Scenario, success.settle_steps)},
    {.info = {FMPC_KEY(success.settle_speed), .kind = Kind::kNumber, .unit = "m/s",
              .doc = "noise keeps commands jittering by a few cm/s, so settled means converged and no longer flying fast",
              .flags = F::kExtra, .range = F::kPositive},
     FMPC_REF(Scenario, success.settle_speed)},
    {.info = {FMPC_KEY(dynamics), .kind = Kind::kMapping,
              .doc = "the vehicle model and, for mujoco, its own keys ([dynamics (mujoco)](#dynamics-mujoco))",
              .flags = F::kBlock | F::kExtra}},
    {.info = {.key = "dynamics.model", .member = "dynamics.model", .kind = Kind::kChoice,
              .doc = "`kinematic` is Eq. 6; `mujoco` flies MuJoCo rigid bodies with a low-level controller (dyn/, built "
                     "with `FMPC_WITH_MUJOCO`; otherwise \"not available in this build\")",
              .flags = F::kRequired | F::kExtra, .choices = kModels},
     .ref = [](Scenario& s) -> F::Ref { return &s.dynamics.model; }},
    // Issue 14: a virtual leader and events (docs/scenario.md, "mission"). Absent: nothing changes.
    {.info = {FMPC_KEY(mission), .kind = Kind::kMapping,
              .doc = "a virtual leader and events in time: goals, waypoints, formation changes (below); absent: none",
              .flags = F::kBlock, .default_text = "none"}},
    {.info = {FMPC_KEY(mission.leader), .kind = Kind::kMapping,
              .doc = "a virtual leader: where the formation's reference point should be; absent: none (the "
                     "formation forms where consensus puts it)",
              .flags = F::kBlock, .default_text = "none"}},
    {.info = {FMPC_KEY(mission.leader.position), .kind = Kind::kVector, .unit = "m", .doc = "the leader's start",
              .default_text = "mean of (agent position - displacement)"},
     FMPC_REF(Scenario, mission.leader.position), .active = has_leader},
    {.info = {FMPC_KEY(mission.leader.speed), .kind = Kind::kNumber, .unit = "m/s", .doc = "its speed along goals and waypoints",
              .range = F::kPositive},
     FMPC_REF(Scenario, mission.leader.speed), .active = has_leader},
    {.info = {.key = "mission.leader.informed", .member = "mission.leader.informed", .kind = Kind::kShape,
              .doc = "who hears the leader: `all` or a list of quadcopter ids; the others follow it through the graph",
              .default_text = "all"}},
    {.info = {FMPC_KEY(mission.leader.gain), .kind = Kind::kNumber,
              .doc = "g: weight of the leader term in an informed quadcopter's consensus (Eq. 11 / 33 extended)",
              .range = F::kPositive},
     FMPC_REF(Scenario, mission.leader.gain), .active = has_leader},
    {.info = {FMPC_KEY(mission.events), .kind = Kind::kList,
              .doc = "in non-decreasing time, each applies from its `at` on (below)", .default_text = "[]"}},
};

// The keys of one mission event (mission.events[e].<key>): `at` and exactly one of goal,
// waypoints and formation (read and written by their own code).
const Field<MissionEvent> kEventFields[] = {
    {.info = {FMPC_KEY(at), .kind = Kind::kNumber, .unit = "s", .doc = "the event applies from this time on",
              .flags = F::kRequired, .range = F::kNonNegative},
     FMPC_REF(MissionEvent, at)},
    {.info = {.key = "goal", .member = "points", .kind = Kind::kVector, .unit = "m",
              .doc = "the leader flies straight to this point and holds it"}},
    {.info = {.key = "waypoints", .member = "points", .kind = Kind::kShape, .unit = "m",
              .doc = "`[[x, y, z], ...]`: the leader flies along these in order and holds the last"}},
    {.info = {.key = "formation", .member = "formation", .kind = Kind::kShape, .unit = "m",
              .doc = "`[[dx, dy, dz], ...]`: new displacements, one per quadcopter (slot s: the s-th), at least D apart"}},
    {.info = {FMPC_KEY(assign), .kind = Kind::kChoice,
              .doc = "formation only: `keep` each quadcopter on its slot; `optimal` reassigns slots to minimise the "
                     "largest travel, ties broken by the total (docs/simulation.md, \"Missions\")",
              .choices = kAssignRules},
     FMPC_REF(MissionEvent, assign)},
};

const Field<AgentSpec> kAgentFields[] = {
    {.info = {FMPC_KEY(position), .kind = Kind::kVector, .unit = "m", .doc = "x_i(0)", .flags = F::kRequired},
     FMPC_REF(AgentSpec, position)},
    {.info = {FMPC_KEY(displacement), .kind = Kind::kVector, .unit = "m",
              .doc = "d_i (Eq. 2); the formation is reached up to a translation", .flags = F::kRequired},
     FMPC_REF(AgentSpec, displacement)},
    {.info = {FMPC_KEY(controlled), .kind = Kind::kFlag,
              .doc = "false: hovers in place (the anchor of Sec. 4.3) and still broadcasts"},
     FMPC_REF(AgentSpec, controlled)},
};

const Field<Obstacle> kObstacleFields[] = {
    {.info = {FMPC_KEY(type), .kind = Kind::kChoice,
              .doc = "cylinder: an infinite vertical column; sphere (in the x-y mode a column through its centre); box",
              .flags = F::kRequired, .choices = kObstacleTypes},
     FMPC_REF(Obstacle, type)},
    {.info = {FMPC_KEY(center), .kind = Kind::kVector, .unit = "m", .doc = "sphere: [x, y, z]; cylinder: [x, y]",
              .flags = F::kRequired},
     FMPC_REF(Obstacle, center)},
    {.info = {FMPC_KEY(radius), .kind = Kind::kNumber, .unit = "m", .doc = "sphere, cylinder (0: a point, a line)",
              .flags = F::kRequired, .range = F::kNonNegative},
     FMPC_REF(Obstacle, radius)},
    {.info = {FMPC_KEY(min), .kind = Kind::kVector, .unit = "m", .doc = "box: lower corner", .flags = F::kRequired},
     FMPC_REF(Obstacle, min)},
    {.info = {FMPC_KEY(max), .kind = Kind::kVector, .unit = "m", .doc = "box: upper corner, >= min",
              .flags = F::kRequired},
     FMPC_REF(Obstacle, max)},
};

#undef FMPC_KEY
#undef FMPC_REF

std::string num(double v) { return detail::format_number(v); }

const fields::Relation<Scenario> kScenarioRelations[] = {
    {"dt",  // set together by the reader (dt's on_set); a scenario edited in code may not
     [](const Scenario& s) {
       return s.controller.period == s.dt ? std::string()
                                          : "controller.period " + num(s.controller.period) + " differs from dt " + num(s.dt);
     }},
    {"duration",
     [](const Scenario& s) {
       return s.steps() >= 1 ? std::string() : num(s.duration) + " is shorter than one control period dt (" + num(s.dt) + ")";
     }},
    {"network",
     [](const Scenario& s) {
       return s.network.active() && s.second_pass ? "loss or delay cannot be combined with controller.second_pass" : std::string();
     }},
    {"network.delay",
     [](const Scenario& s) {
       const int periods = s.network.delay_steps(s.dt);
       return periods <= NetworkSettings::kMaxDelaySteps
                  ? std::string()
                  : num(s.network.delay) + " s is " + std::to_string(periods) + " control periods; at most " +
                        std::to_string(NetworkSettings::kMaxDelaySteps) + " are simulated";
     }},
    {"controller.max_neighbours",
     [](const Scenario& s) {
       int max_in = 0, worst = 0;
       for (int i = 0; i < s.adjacency.rows(); ++i)
         if (const int in = static_cast<int>(s.adjacency.row(i).count()); in > max_in) {
           max_in = in;
           worst = i;
         }
       return max_in <= s.controller.max_neighbours ? std::string()
                                                    : std::to_string(s.controller.max_neighbours) + " is less than the " +
                                                          std::to_string(max_in) + " neighbours of quadcopter " + std::to_string(worst);
     }},
};

// The controller's member path for a key "controller.<key>" (the scenario's own entries are
// spliced in after this one, so that files keep the order they have always had).
constexpr std::string_view kControllerExtrasAfter = "max_obstacles";

std::vector<ScenarioKey> make_keys() {
  std::vector<ScenarioKey> keys;
  auto own = [&](const Field<Scenario>& f) { keys.push_back({std::string(f.info.key), &f.info, &f, nullptr}); };
  const auto is_extra = [](const Field<Scenario>& f) { return f.info.key.starts_with("controller."); };
  for (const Field<Scenario>& f : kScenarioFields) {
    if (is_extra(f)) continue;
    own(f);
    // A controller member given at the top level (dt): described by the controller's entry.
    for (const auto& c : controller_fields())
      if (c.info.has(F::kTopLevel) && c.info.key == f.info.key) keys.back().info = &c.info;
    if (f.info.key != "controller") continue;
    for (const auto& c : controller_fields()) {
      if (c.info.has(F::kTopLevel)) continue;  // dt: the scenario's own key
      keys.push_back({"controller." + std::string(c.info.key), &c.info, nullptr, &c});
      if (c.info.key == kControllerExtrasAfter)
        for (const Field<Scenario>& e : kScenarioFields)
          if (is_extra(e)) own(e);
    }
  }
  return keys;
}

}  // namespace

fields::Ref ScenarioKey::ref(Scenario& s) const {
  if (own != nullptr && own->ref != nullptr) return own->ref(s);
  if (controller != nullptr && controller->ref != nullptr) return controller->ref(s.controller);
  return {};
}
bool ScenarioKey::has_member() const { return (own != nullptr && own->ref != nullptr) || (controller != nullptr && controller->ref != nullptr); }
void ScenarioKey::on_set(Scenario& s) const {
  if (own != nullptr && own->on_set != nullptr) own->on_set(s);
  if (controller != nullptr && controller->on_set != nullptr) controller->on_set(s.controller);
}
bool ScenarioKey::active(const Scenario& s) const {
  return own != nullptr ? own->is_active(s) : controller->is_active(s.controller);
}
std::string_view ScenarioKey::name() const {
  const std::string_view p = path;
  return p.substr(p.rfind('.') + 1);
}
std::string_view ScenarioKey::parent() const {
  const std::string_view p = path;
  const auto dot = p.rfind('.');
  return dot == std::string_view::npos ? std::string_view() : p.substr(0, dot);
}
std::string ScenarioKey::field() const {
  if (controller != nullptr) return "ControllerSettings::" + std::string(info->member);
  std::string f = "Scenario::" + std::string(own->info.member);
  if (info != &own->info) f += ", ControllerSettings::" + std::string(info->member);  // dt
  return f;
}

std::span<const ScenarioKey> scenario_keys() {
  static const std::vector<ScenarioKey> keys = make_keys();
  return keys;
}

const ScenarioKey* find_scenario_key(std::string_view path) {
  for (const ScenarioKey& k : scenario_keys())
    if (k.path == path) return &k;
  return nullptr;
}

const fields::Field<Obstacle>& detail::obstacle_field(std::string_view key) {
  for (const auto& f : kObstacleFields)
    if (f.info.key == key) return f;
  throw std::logic_error("obstacle_field: no key '" + std::string(key) + "'");
}

std::span<const fields::Field<AgentSpec>> agent_fields() { return kAgentFields; }
std::span<const fields::Field<MissionEvent>> event_fields() { return kEventFields; }
std::span<const fields::Field<Obstacle>> obstacle_fields() { return kObstacleFields; }
std::span<const fields::Relation<Scenario>> scenario_relations() { return kScenarioRelations; }

// ---- the key tables of docs/scenario.md -------------------------------------------------------

namespace {

std::string cell(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

//! What a key accepts: "> 0", "1..50", "robust | paper", "[x, y, z]", ...
std::string values(const fields::Info& info) {
  using fields::Kind;
  switch (info.kind) {
    case Kind::kNumber: return info.range.text();
    case Kind::kInteger: return info.ints.text();
    case Kind::kFlag: return "true | false";
    case Kind::kChoice: {
      std::string t;
      for (const auto c : info.choices) t += (t.empty() ? "" : " | ") + std::string(c);
      return t;
    }
    case Kind::kText: return "text";
    case Kind::kVector: {
      std::string t = info.size == 2 ? "[x, y]" : "[x, y, z]";
      if (const std::string r = info.range.text(); r != "any") t += ", each " + r;
      return t;
    }
    case Kind::kBounds: {
      std::string t = "a " + info.range.text() + " for [-a, a], or [min, max] with ";
      const std::string lo = info.min_range.text(), hi = info.max_range.text();
      return t + (lo == "any" && hi == "any" ? "min < max" : "min " + lo + ", max " + hi);
    }
    case Kind::kMapping: return info.has(fields::kScalarForm) ? "mapping, or a number" : "mapping";
    case Kind::kList: return "list";
    case Kind::kShape: return "see below";
  }
  return "";
}

//! The default as a file writes it; for a controller key also the paper formulation's if it differs.
std::string default_of(const fields::Info& info, const fields::Ref& robust, const fields::Ref& paper) {
  if (!info.default_text.empty()) return std::string(info.default_text);
  if (info.has(fields::kRequired)) return "**required**";
  if (std::holds_alternative<std::monostate>(robust)) return "";
  std::string t = detail::value_text(info, robust);
  if (!std::holds_alternative<std::monostate>(paper))
    if (const std::string p = detail::value_text(info, paper); p != t) t += " (paper: " + p + ")";
  return t;
}

// Defaults that the reader derives from other keys when a file does not give them.
struct DerivedDefault {
  std::string_view path, text;
};
constexpr DerivedDefault kDerivedDefaults[] = {
    {"controller.max_neighbours", "max(16, the largest number of neighbours)"},
    {"controller.max_sensed", "max(16, max_neighbours)"},
};

std::string row(const std::string& path, const fields::Info& info, const std::string& field, const std::string& def) {
  const std::string doc = (info.has(fields::kExtra) ? "*extra*: " : "") + std::string(info.doc);
  return "| `" + path + "` | " + cell(values(info)) + " | " + cell(info.unit) + " | " + cell(def) + " | " + cell(doc) + " | `" +
         field + "` |\n";
}

template <class S>
void item_rows(std::string& out, const std::string& list, const std::string& owner, std::span<const Field<S>> fields) {
  const S defaults{};
  for (const auto& f : fields)
    out += row(list + "." + std::string(f.info.key), f.info, owner + "::" + std::string(f.info.member),
               default_of(f.info, f.ref != nullptr ? f.member(defaults) : F::Ref{}, {}));
}

}  // namespace

std::vector<std::string> key_table_sections() { return {"scenario", "controller", "mission"}; }

std::string key_table(const std::string& section) {
  if (section != "scenario" && section != "controller" && section != "mission")
    throw std::invalid_argument("key_table: no section '" + section + "'");
  const bool controller = section == "controller";
  auto section_of = [](const std::string& path) {
    return path.starts_with("controller.") ? "controller" : path.starts_with("mission") ? "mission" : "scenario";
  };
  Scenario robust;
  Scenario paper;
  paper.controller.apply_formulation_defaults(Formulation::kPaper);
  std::string out = controller ? "| key | values | unit | default (robust) | meaning | field |\n"
                               : "| key | values | unit | default | meaning | field |\n";
  out += "|---|---|---|---|---|---|\n";
  for (const ScenarioKey& k : scenario_keys()) {
    if (section_of(k.path) != section) continue;
    // Controller keys also show the paper formulation's default (not formulation itself: it selects).
    const bool paper_note = k.controller != nullptr && !k.info->has(F::kFirst);
    std::string def = default_of(*k.info, k.ref(robust), paper_note ? k.ref(paper) : fields::Ref{});
    for (const auto& d : kDerivedDefaults)
      if (d.path == k.path) def = std::string(d.text);
    out += row(k.path, *k.info, k.field(), def);
    if (k.path == "agents") item_rows(out, "agents[i]", "AgentSpec", agent_fields());
    if (k.path == "obstacles") item_rows(out, "obstacles[k]", "Obstacle", obstacle_fields());
    if (k.path == "mission.events") item_rows(out, "mission.events[e]", "MissionEvent", event_fields());
  }
  return out;
}

std::string with_key_tables(const std::string& markdown) {
  std::string out = markdown;
  for (const std::string& section : key_table_sections()) {
    const std::string begin = "<!-- keys: " + section + " -->\n", end = "<!-- end keys -->";
    const size_t b = out.find(begin);
    const size_t e = b == std::string::npos ? b : out.find(end, b);
    if (e == std::string::npos)
      throw std::invalid_argument("no generated key table '" + section + "' (a block from '" + begin.substr(0, begin.size() - 1) +
                                  "' to '" + end + "')");
    out.replace(b + begin.size(), e - b - begin.size(), key_table(section));
  }
  return out;
}

}  // namespace fmpc::sim
