// Scenario loader: every bad-input case of issue 3 section 3 with the message it must give, the
// spanning-tree check in both directions, the formulation defaults and the writer round trip.
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/scenario_keys.hpp>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace fmpc::sim {
namespace {

const char* kBase = R"(name: test
seed: 3
dt: 0.1
duration: 5
agents:
  - {position: [0, 0, 1], displacement: [0, 0, 0]}
  - {position: [2, 0, 1], displacement: [1, 0, 0]}
  - {position: [0, 2, 1], displacement: [0, 1, 0]}
graph: complete
controller:
  prediction_horizon: 15
  control_horizon: 10
  collision: {safety_distance: 0.5}
  connectivity: {max_distance: 3.0}
)";

//! kBase with the line starting with `key` replaced by `line` (or `line` appended if no such line).
std::string with(const std::string& key, const std::string& line, std::string text = kBase) {
  const auto pos = text.find("\n" + key);
  if (pos == std::string::npos) return text + line + "\n";
  const auto end = text.find('\n', pos + 1);
  return text.replace(pos + 1, end - pos - 1, line);
}

//! The message of the ScenarioError that parsing `text` throws ("" if none).
std::string error_of(const std::string& text) {
  try {
    parse_scenario(text, "t.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR(text, expected)                                                   \
  do {                                                                                 \
    const std::string msg_ = error_of(text);                                           \
    EXPECT_NE(msg_.find(expected), std::string::npos) << "message: '" << msg_ << "'"; \
    EXPECT_EQ(msg_.rfind("t.yaml: ", 0), 0u) << "message: '" << msg_ << "'";          \
  } while (0)

TEST(Scenario, ParsesTheBase) {
  const Scenario s = parse_scenario(kBase, "t.yaml");
  EXPECT_EQ(s.name, "test");
  EXPECT_EQ(s.seed, 3u);
  EXPECT_EQ(s.size(), 3);
  EXPECT_EQ(s.steps(), 50);
  EXPECT_EQ(s.adjacency, complete_graph(3));
  EXPECT_EQ(s.agents[1].displacement, Eigen::Vector3d(1, 0, 0));
  EXPECT_DOUBLE_EQ(s.controller.period, 0.1);
  EXPECT_TRUE(s.agents[2].controlled);
}

TEST(Scenario, ErrorsNameFileKeyAndProblem) {
  EXPECT_ERROR(with("  connectivity", "  connectivity: {max_distance: 0.4}"),
               "t.yaml: controller.connectivity.max_distance: 0.4 must be greater than "
               "controller.collision.safety_distance (0.5)");
}

TEST(Scenario, MissingRequiredKey) {
  EXPECT_ERROR(with("duration", "# no duration"), "duration: required key is missing");
  EXPECT_ERROR(with("graph", "# no graph"), "graph: required key is missing");
  EXPECT_ERROR(with("  - {position: [2, 0, 1]", "  - {position: [2, 0, 1]}"), "agents[1].displacement: required key is missing");
}

TEST(Scenario, UnknownKeyWithSuggestion) {
  EXPECT_ERROR(with("duration", "duraton: 5"), "unknown key 'duraton' (did you mean 'duration'?)");
  EXPECT_ERROR(with("  prediction_horizon", "  predicton_horizon: 15"),
               "controller: unknown key 'predicton_horizon' (did you mean 'prediction_horizon'?)");
  EXPECT_ERROR(with("  collision", "  collision: {safety_distnce: 0.5}"),
               "controller.collision: unknown key 'safety_distnce' (did you mean 'safety_distance'?)");
  EXPECT_ERROR(with("graph", "graph: compelte"), "graph: 'compelte' is not one of complete (did you mean 'complete'?)");
}

TEST(Scenario, WrongType) {
  EXPECT_ERROR(with("dt", "dt: fast"), "dt: expected a number, got 'fast'");
  EXPECT_ERROR(with("  prediction_horizon", "  prediction_horizon: 1.5"), "controller.prediction_horizon: expected an integer, got '1.5'");
  EXPECT_ERROR("duration: 5\nagents: 3\ngraph: complete\n", "agents: expected a non-empty list of quadcopters, got '3'");
  EXPECT_ERROR(with("seed", "seed: [1, 2]"), "seed: expected an integer, got a list");
  EXPECT_ERROR(with("  - {position: [0, 0, 1]", "  - {position: [0, 0, 1], displacement: [0, 0, 0], controlled: maybe}"),
               "agents[0].controlled: expected true or false, got 'maybe'");
  EXPECT_ERROR(with("  - {position: [0, 0, 1]", "  - {position: [0, 0], displacement: [0, 0, 0]}"),
               "agents[0].position: expected a list of 3 numbers, got a list of 2");
  EXPECT_ERROR(with("  collision", "  collision: 0.5"), "controller.collision: expected a mapping, got '0.5'");
}

TEST(Scenario, NanAndInfinity) {
  EXPECT_ERROR(with("dt", "dt: .nan"), "dt: .nan is not a number (NaN)");
  EXPECT_ERROR(with("duration", "duration: .inf"), "duration: .inf must be finite");
  EXPECT_ERROR(with("  - {position: [0, 0, 1]", "  - {position: [0, nan, 1], displacement: [0, 0, 0]}"),
               "agents[0].position[1]: nan is not a number (NaN)");
  // An infinite sensing radius is allowed (it is the default).
  EXPECT_EQ(error_of(with("  collision", "  collision: {safety_distance: 0.5, sensing_radius: .inf}")), "");
}

TEST(Scenario, ZeroOrNegativeDistancesAndPeriods) {
  EXPECT_ERROR(with("dt", "dt: 0"), "dt: 0 must be greater than 0");
  EXPECT_ERROR(with("dt", "dt: -0.1"), "dt: -0.1 must be greater than 0");
  EXPECT_ERROR(with("duration", "duration: 0"), "duration: 0 must be greater than 0");
  EXPECT_ERROR(with("  collision", "  collision: {safety_distance: 0}"), "controller.collision.safety_distance: 0 must be greater than 0");
  EXPECT_ERROR(with("  connectivity", "  connectivity: {max_distance: -3}"), "controller.connectivity.max_distance: -3 must be greater than 0");
  EXPECT_ERROR(with("  collision", "  collision: {sensing_radius: 0}"), "controller.collision.sensing_radius: 0 must be greater than 0");
  EXPECT_ERROR("duration: 5\nagents: [{position: [0,0,0], displacement: [0,0,0]}]\ngraph: complete\n"
               "obstacles: [{type: sphere, center: [5, 5, 5], radius: -1}]\n",
               "obstacles[0].radius: -1 must not be negative");
}

TEST(Scenario, ConnectivityNotBeyondSafety) {
  EXPECT_ERROR(with("  connectivity", "  connectivity: {max_distance: 0.5}"),
               "controller.connectivity.max_distance: 0.5 must be greater than controller.collision.safety_distance (0.5)");
}

TEST(Scenario, ControlHorizonNotBeyondPrediction) {
  EXPECT_ERROR(with("  control_horizon", "  control_horizon: 20"),
               "controller.control_horizon: 20 must not exceed controller.prediction_horizon (15)");
  EXPECT_ERROR(with("  prediction_horizon", "  prediction_horizon: 51"), "controller.prediction_horizon: 51 must be in [1, 50]");
}

TEST(Scenario, AdjacencyShape) {
  EXPECT_ERROR(with("graph", "graph: {adjacency: [[0, 1, 1], [1, 0, 1]]}"),
               "graph.adjacency[0]: has 3 entries but the matrix has 2 rows (it must be square)");
  EXPECT_ERROR(with("graph", "graph: {adjacency: [[0, 1], [1, 0]]}"),
               "graph.adjacency: is 2 x 2 but there are 3 quadcopters");
  EXPECT_ERROR(with("graph", "graph: {adjacency: [[1, 1, 1], [1, 0, 1], [1, 1, 0]]}"),
               "graph.adjacency[0][0]: a quadcopter cannot receive from itself");
  EXPECT_ERROR(with("graph", "graph: {adjacency: [[0, 2, 1], [1, 0, 1], [1, 1, 0]]}"), "graph.adjacency[0][1]: 2 must be in [0, 1]");
}

TEST(Scenario, EdgeIndexOutOfRange) {
  EXPECT_ERROR(with("graph", "graph: {edges: [[0, 1], [1, 3]]}"), "graph.edges[1][1]: 3 must be in [0, 2]");
  EXPECT_ERROR(with("graph", "graph: {edges: [[0, 1], [-1, 2]]}"), "graph.edges[1][0]: -1 must be in [0, 2]");
  EXPECT_ERROR(with("graph", "graph: {edges: [[0, 0]]}"), "graph.edges[0]: an edge must join two different quadcopters");
  const Scenario s = parse_scenario(with("graph", "graph: {edges: [[0, 1], [1, 2]]}"), "t.yaml");
  EXPECT_EQ(s.adjacency, undirected_graph(3, {{0, 1}, {1, 2}}));
}

// Assumption 3: information flows j -> i when i receives from j (adjacency(i, j) = 1); a spanning
// tree needs a root whose information reaches everybody.
TEST(Scenario, SpanningTreeBothDirections) {
  // 1 and 2 receive from 0: 0 is a root. Accepted.
  Eigen::MatrixXi star_out(3, 3);
  star_out << 0, 0, 0, 1, 0, 0, 1, 0, 0;
  EXPECT_EQ(spanning_tree_root(star_out), 0);
  EXPECT_EQ(error_of(with("graph", "graph: {adjacency: [[0, 0, 0], [1, 0, 0], [1, 0, 0]]}")), "");
  // The transpose: 0 receives from 1 and 2, who receive from nobody. 1 never hears of 2: rejected.
  EXPECT_EQ(spanning_tree_root(star_out.transpose()), -1);
  EXPECT_ERROR(with("graph", "graph: {adjacency: [[0, 1, 1], [0, 0, 0], [0, 0, 0]]}"),
               "graph: has no spanning tree (Assumption 3)");
  // A directed chain 0 -> 1 -> 2 (1 receives from 0, 2 from 1) has root 0; reversed, root 2.
  Eigen::MatrixXi chain(3, 3);
  chain << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  EXPECT_EQ(spanning_tree_root(chain), 0);
  EXPECT_EQ(spanning_tree_root(chain.transpose()), 2);
  // Two separate pairs: never.
  EXPECT_EQ(spanning_tree_root(undirected_graph(4, {{0, 1}, {2, 3}})), -1);
  // The Bebop graph of Sec. 4.3 in our convention: the anchor (2) is the root.
  Eigen::MatrixXi bebop(3, 3);
  bebop << 0, 1, 1, 1, 0, 1, 0, 0, 0;
  EXPECT_EQ(spanning_tree_root(bebop), 2);
}

TEST(Scenario, StartsTooClose) {
  EXPECT_ERROR(with("  - {position: [2, 0, 1]", "  - {position: [0.3, 0, 1], displacement: [1, 0, 0]}"),
               "agents[1].position: starts 0.3 m from quadcopter 0, closer than controller.collision.safety_distance (0.5) in the x-y plane");
  // In the x-y mode a quadcopter straight above another is too close as well.
  EXPECT_ERROR(with("  - {position: [2, 0, 1]", "  - {position: [0, 0, 3], displacement: [1, 0, 0]}"), "starts 0 m from quadcopter 0");
  // ... but not in the xyz mode.
  EXPECT_EQ(error_of(with("  collision", "  collision: {safety_distance: 0.5, plane: xyz}",
                          with("  - {position: [2, 0, 1]", "  - {position: [0, 0, 3], displacement: [1, 0, 0]}"))),
            "");
}

TEST(Scenario, StartsInsideAnObstacle) {
  EXPECT_ERROR(with("controller", "obstacles: [{type: cylinder, center: [2.05, 0], radius: 0.1}]\ncontroller:"),
               "agents[1].position: starts inside obstacles[0]");
  EXPECT_ERROR(with("controller", "obstacles: [{type: box, min: [-1, -1, 0], max: [0.5, 0.5, 3]}]\ncontroller:"),
               "agents[0].position: starts inside obstacles[0]");
  // Closer than D but outside: a warning, not an error.
  const Scenario s = parse_scenario(with("controller", "obstacles: [{type: cylinder, center: [2.3, 0], radius: 0.1}]\ncontroller:"), "t.yaml");
  const auto w = validate_scenario(s);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("agents[1].position: starts 0.2 m from obstacles[0]"), std::string::npos) << w[0];
}

TEST(Scenario, EmptyAndNotYaml) {
  EXPECT_ERROR("", "the file is empty");
  EXPECT_ERROR("# only a comment\n", "the file is empty");
  EXPECT_ERROR("agents: [unclosed\n", "not valid YAML");
  EXPECT_ERROR("just some words\n", "expected a mapping of scenario keys at the top level");
  EXPECT_ERROR(std::string("\x89PNG\r\n\x1a\n\0\0\0", 11), "t.yaml: ");
  try {
    load_scenario("/nonexistent/file.yaml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/file.yaml: cannot be opened");
  }
}

TEST(Scenario, DuplicateKey) { EXPECT_ERROR(std::string(kBase) + "seed: 4\n", "seed: given twice"); }

TEST(Scenario, FormulationSetsDefaultsThatExplicitKeysOverride) {
  const Scenario paper = parse_scenario(with("controller", "controller:\n  formulation: paper"), "t.yaml");
  EXPECT_EQ(paper.controller.formulation, Formulation::kPaper);
  EXPECT_EQ(paper.controller.neighbour_prediction, NeighbourPrediction::kFirstInput);
  EXPECT_EQ(paper.controller.collision.form, DistanceForm::kAveraged);
  EXPECT_FALSE(paper.controller.deadlock.enabled);
  // The explicit key wins whatever its position in the mapping.
  const Scenario mixed = parse_scenario(
      with("controller", "controller:\n  neighbour_prediction: plan\n  formulation: paper\n  deadlock: {enabled: true}"), "t.yaml");
  EXPECT_EQ(mixed.controller.neighbour_prediction, NeighbourPrediction::kPlan);
  EXPECT_EQ(mixed.controller.collision.form, DistanceForm::kAveraged);
  EXPECT_TRUE(mixed.controller.deadlock.enabled);
}

TEST(Scenario, ScalarAndStructuredForms) {
  const Scenario s = parse_scenario(
      with("controller", "controller:\n  consensus_weight: {min: 20, max: 100, error_threshold: 3}\n  velocity_limit: [-1, 2]"), "t.yaml");
  EXPECT_DOUBLE_EQ(s.controller.consensus_weight.min, 20);
  EXPECT_DOUBLE_EQ(s.controller.consensus_weight.max, 100);
  EXPECT_DOUBLE_EQ(s.controller.consensus_weight.error_threshold, 3);
  EXPECT_EQ(s.controller.velocity_min, Eigen::Vector3d::Constant(-1));
  EXPECT_EQ(s.controller.velocity_max, Eigen::Vector3d::Constant(2));
  EXPECT_ERROR(with("controller", "controller:\n  velocity_limit: [2, 1]"), "controller.velocity_limit: minimum 2 must be less than maximum 1");
  EXPECT_ERROR(with("controller", "controller:\n  consensus_weight: {min: 20, max: 100}"), "error_threshold (> 0) is required when min != max");
  // Input-rate limit (issue 5): off by default, a scalar or [min, max], finite, min < 0 < max.
  EXPECT_FALSE(s.controller.rate_limited());
  const Scenario a = parse_scenario(with("controller", "controller:\n  acceleration_limit: 4.5"), "t.yaml");
  EXPECT_EQ(a.controller.acceleration_min, Eigen::Vector3d::Constant(-4.5));
  EXPECT_EQ(a.controller.acceleration_max, Eigen::Vector3d::Constant(4.5));
  const Scenario b = parse_scenario(with("controller", "controller:\n  acceleration_limit: [-3, 6]"), "t.yaml");
  EXPECT_EQ(b.controller.acceleration_min, Eigen::Vector3d::Constant(-3));
  EXPECT_EQ(b.controller.acceleration_max, Eigen::Vector3d::Constant(6));
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: 0"), "t.yaml: controller.acceleration_limit: 0 must be greater than 0");
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: .inf"), "t.yaml: controller.acceleration_limit: ");
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: .nan"), "t.yaml: controller.acceleration_limit: ");
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: [1, 2]"), "controller.acceleration_limit: minimum 1 must be less than 0");
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: [-1, -0.5]"), "controller.acceleration_limit: maximum -0.5 must be greater than 0");
  EXPECT_ERROR(with("controller", "controller:\n  acceleration_limit: [-1, .inf]"), "controller.acceleration_limit[1]: ");
}

TEST(Scenario, Dynamics) {
  EXPECT_EQ(parse_scenario(std::string(kBase) + "dynamics: {model: kinematic}\n", "t.yaml").dynamics.model, "kinematic");
#ifdef FMPC_HAVE_MUJOCO
  EXPECT_ERROR(std::string(kBase) + "dynamics: {model: mujoco, mass: 0.5}\n", "dynamics: unknown key 'mass'");
#else
  EXPECT_ERROR(std::string(kBase) + "dynamics: {model: mujoco, mass: 0.5}\n", "dynamics.model: mujoco is not available in this build");
#endif
  EXPECT_ERROR(std::string(kBase) + "dynamics: {model: mujco}\n", "(did you mean 'mujoco'?)");
  EXPECT_ERROR(std::string(kBase) + "dynamics: {model: kinematic, mass: 1}\n", "dynamics: unknown key 'mass'");
}

TEST(Scenario, WriterRoundTrip) {
  const std::string text = std::string(kBase) + R"(obstacles:
  - {type: cylinder, center: [0.5, 0.5], radius: 0.1}
  - {type: sphere, center: [1, 1, 5], radius: 0.2}
  - {type: box, min: [5, 5, 0], max: [5.5, 6, 3]}
noise: {position_stddev: 0.0123456789}
success: {formation_tolerance: 0.07, stop_when_settled: true}
)";
  Scenario a = parse_scenario(with("graph", "graph: {adjacency: [[0, 0, 0], [1, 0, 0], [1, 1, 0]]}", text), "t.yaml");
  a.agents[2].controlled = false;
  a.controller.apply_formulation_defaults(Formulation::kPaper);  // infinite soft ranges
  a.controller.consensus_weight = {20, 100, 3};
  a.controller.workspace = {true, Eigen::Vector3d(-3, -3, 0), Eigen::Vector3d(3, 3, 3)};
  a.second_pass = true;
  a.controller.fast_path = false;
  a.controller.acceleration_min = Eigen::Vector3d::Constant(-2.5);
  a.controller.acceleration_max = Eigen::Vector3d::Constant(3.5);
  a.dt = a.controller.period = 1.0 / 30.0;  // not a short decimal
  const std::string y = write_scenario(a);
  const Scenario b = parse_scenario(y, "written.yaml");
  EXPECT_EQ(write_scenario(b), y);
  EXPECT_EQ(b.dt, a.dt);
  EXPECT_EQ(b.adjacency, a.adjacency);
  EXPECT_FALSE(b.agents[2].controlled);
  ASSERT_EQ(b.obstacles.size(), 3u);
  EXPECT_EQ(b.obstacles[2].max, a.obstacles[2].max);
  EXPECT_EQ(b.obstacles[1].center, a.obstacles[1].center);
  EXPECT_EQ(b.noise.position_stddev, 0.0123456789);
  EXPECT_EQ(b.controller.formulation, Formulation::kPaper);
  EXPECT_EQ(b.controller.collision.soft_range, a.controller.collision.soft_range);
  EXPECT_EQ(b.controller.consensus_weight.max, 100);
  EXPECT_TRUE(b.controller.workspace.enabled);
  EXPECT_EQ(b.controller.workspace.min, a.controller.workspace.min);
  EXPECT_TRUE(b.second_pass);
  EXPECT_FALSE(b.controller.fast_path);
  EXPECT_EQ(b.controller.acceleration_min, a.controller.acceleration_min);
  EXPECT_EQ(b.controller.acceleration_max, a.controller.acceleration_max);
  EXPECT_TRUE(b.success.stop_when_settled);
  EXPECT_EQ(b.seed, a.seed);
}


// ---- the key list -------------------------------------------------------------------------------

//! kBase, every key explicit, with the key at `path` ("controller.collision.margin") set to `value`.
std::string with_key(const std::string& path, const std::string& value) {
  YAML::Node root = YAML::Load(write_scenario(parse_scenario(kBase, "t.yaml")));
  YAML::Node node = root;
  std::vector<YAML::Node> chain{root};
  std::stringstream parts(path);
  std::vector<std::string> names;
  for (std::string part; std::getline(parts, part, '.');) names.push_back(part);
  for (size_t i = 0; i + 1 < names.size(); ++i) {
    YAML::Node next = chain.back()[names[i]];
    if (!next.IsMap()) next = YAML::Node(YAML::NodeType::Map);
    chain.back()[names[i]] = next;
    chain.push_back(next);
  }
  chain.back()[names.back()] = YAML::Load(value);
  YAML::Emitter e;
  e << root;
  return e.c_str();
}

//! Values just outside a key's range (none if it has no finite end).
std::vector<std::string> outside(const fields::Info& info) {
  std::vector<std::string> v;
  auto text = [](double x) {
    std::ostringstream s;
    s.precision(17);
    s << x;
    return s.str();
  };
  if (info.kind == fields::Kind::kNumber) {
    if (std::isfinite(info.range.lo)) v.push_back(text(info.range.lo_open ? info.range.lo : info.range.lo - 1.0));
    if (std::isfinite(info.range.hi)) v.push_back(text(info.range.hi_open ? info.range.hi : info.range.hi + 1.0));
  } else if (info.kind == fields::Kind::kInteger) {
    if (info.ints.lo > std::numeric_limits<long long>::min()) v.push_back(std::to_string(info.ints.lo - 1));
    if (info.ints.hi < std::numeric_limits<long long>::max()) v.push_back(std::to_string(info.ints.hi + 1));
  }
  return v;
}

// Every number key's range holds where a file's value enters (the reader) and where a scenario
// built in code does (validate_scenario): a value just outside fails in both, naming the key.
TEST(ScenarioKeys, EveryRangeIsCheckedWhereTheValueEnters) {
  int checked = 0;
  for (const ScenarioKey& k : scenario_keys()) {
    for (const std::string& bad : outside(*k.info)) {
      const std::string msg = error_of(with_key(k.path, bad));
      EXPECT_EQ(msg.rfind("t.yaml: " + k.path + ": ", 0), 0u) << k.path << " = " << bad << ": '" << msg << "'";
      Scenario s = parse_scenario(kBase, "t.yaml");
      if (k.path.starts_with("mission.")) s.mission.enabled = s.mission.has_leader = true;  // its keys count only then
      const fields::Ref m = k.ref(s);
      if (auto* d = std::get_if<double*>(&m)) **d = std::stod(bad);
      if (auto* i = std::get_if<fields::IntRef>(&m)) i->set(i->member, std::stoll(bad));
      try {
        validate_scenario(s);
        ADD_FAILURE() << k.path << " = " << bad << " accepted in code";
      } catch (const ScenarioError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("t.yaml: " + k.path + ": ", 0), 0u) << e.what();
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 30) << "the key list lost its ranges";
}

// ControllerSettings::validate() (settings built in code) and the scenario reader check the same
// table: every controller key outside its range fails validate() too, named controller.<key>.
TEST(ScenarioKeys, ControllerValidateUsesTheSameRanges) {
  for (const auto& f : controller_fields())
    for (const std::string& bad : outside(f.info)) {
      ControllerSettings c;
      const fields::Ref m = f.ref(c);
      if (auto* d = std::get_if<double*>(&m)) **d = std::stod(bad);
      if (auto* i = std::get_if<fields::IntRef>(&m)) i->set(i->member, std::stoll(bad));
      try {
        c.validate();
        ADD_FAILURE() << f.info.key << " = " << bad << " accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()).rfind("controller." + std::string(f.info.key) + ": ", 0), 0u) << e.what();
      }
    }
}

TEST(ScenarioKeys, EveryKeyIsWrittenAndReadBack) {
  const Scenario a = parse_scenario(kBase, "t.yaml");
  const YAML::Node written = YAML::Load(write_scenario(a));
  // The mission's keys are written when there is one (issue 14: without, nothing of it).
  const YAML::Node with_mission = YAML::Load(write_scenario(parse_scenario(std::string(kBase) + "mission:\n  leader: {}\n", "t.yaml")));
  EXPECT_FALSE(written["mission"].IsDefined());
  for (const ScenarioKey& k : scenario_keys()) {
    if (k.path == "controller.acceleration_limit") continue;  // off: not written
    YAML::Node n = k.path.starts_with("mission") ? with_mission : written;
    std::stringstream parts(k.path);
    for (std::string part; std::getline(parts, part, '.');) n.reset(n[part]);
    EXPECT_TRUE(n.IsDefined()) << k.path << " is not written";
  }
}

// docs/scenario.md's key tables are made from the key list (fmpc schema --update docs/scenario.md).
TEST(ScenarioKeys, DocsTablesAreTheKeyList) {
  std::ifstream f(std::string(FMPC_SOURCE_DIR) + "/docs/scenario.md");
  ASSERT_TRUE(f) << "docs/scenario.md not found";
  std::stringstream text;
  text << f.rdbuf();
  EXPECT_EQ(with_key_tables(text.str()), text.str())
      << "docs/scenario.md's key tables differ from scenario_keys(): run `fmpc schema --update docs/scenario.md`";
}

}  // namespace
}  // namespace fmpc::sim
