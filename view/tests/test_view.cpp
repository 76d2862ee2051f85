// view/: the encodings against known vectors and round trips, the run-folder reader on folders
// written here (and its errors), the panel metrics against brute force, and the page's payload
// decoded back to the trajectory it came from.
#include <fmpc/sim/metrics.hpp>
#include <fmpc/sim/predicted.hpp>
#include <fmpc/view/replay.hpp>

#include "encode.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace fmpc;
using namespace fmpc::view;

namespace {

std::uint64_t test_seed() {
  const char* s = std::getenv("FMPC_TEST_SEED");
  const std::uint64_t seed = s ? std::strtoull(s, nullptr, 10) : 20261217;
  std::printf("seed %llu (FMPC_TEST_SEED)\n", static_cast<unsigned long long>(seed));
  return seed;
}

std::vector<std::uint8_t> unbase64(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::vector<std::uint8_t> out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : s) {
    const int v = value(c);
    if (v < 0) continue;
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((acc >> bits) & 0xff));
    }
  }
  return out;
}

const char* kScenario = R"(name: view test </script> & "quotes"
seed: 3
dt: 0.1
duration: 1
agents:
  - {position: [0, 0, 1], displacement: [2, 0, 0]}
  - {position: [2, 0, 1], displacement: [0, 0, 0]}
  - {position: [1, 2, 1.5], displacement: [1, -2, 0], controlled: false}
graph: {edges: [[0, 1], [1, 2]]}
obstacles:
  - {type: cylinder, center: [1, -1], radius: 0.1}
controller:
  collision: {safety_distance: 0.5}
  connectivity: {max_distance: 3.0}
)";

//! A run folder written the way fmpc run writes one, with a made-up trajectory.
struct Folder {
  fs::path dir;
  sim::Scenario sc;
  sim::Trajectory tr;
  explicit Folder(const std::string& name, int records = 11, std::uint64_t seed = 1) {
    dir = fs::temp_directory_path() / ("fmpc_view_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    sc = sim::parse_scenario(kScenario, "view_test.yaml");
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    tr.agents = sc.size();
    for (int r = 0; r < records; ++r) {
      tr.step.push_back(r);
      tr.time.push_back(r * sc.dt);
      for (int i = 0; i < sc.size(); ++i) {
        // Rounded to micrometres as trajectory.csv writes them; some negative, some large.
        Eigen::Vector3d x = sc.agents[i].position + Eigen::Vector3d(u(rng), u(rng), u(rng)) + Eigen::Vector3d(-123.4567891, 0.0, 0.0) * (i == 1);
        tr.position.push_back(x);
        tr.command.push_back(Eigen::Vector3d(u(rng), 0, 0));
        tr.status.push_back(i == 2 ? sim::AgentStatus::kUncontrolled : r == 3 ? sim::AgentStatus::kRelaxed : sim::AgentStatus::kOptimal);
        tr.solve_us.push_back(10.0f);
      }
    }
    sim::write_run(dir.string(), sc, tr, sim::summarize(sc, tr));
  }
  ~Folder() { fs::remove_all(dir); }
  void write(const std::string& name, const std::string& text) const { std::ofstream(dir / name) << text; }
};

}  // namespace

TEST(Encode, Base64MatchesRfc4648Vectors) {
  const std::pair<std::string, std::string> vectors[] = {
      {"", ""}, {"f", "Zg=="}, {"fo", "Zm8="}, {"foo", "Zm9v"}, {"foob", "Zm9vYg=="}, {"fooba", "Zm9vYmE="}, {"foobar", "Zm9vYmFy"}};
  for (const auto& [plain, coded] : vectors) {
    const std::vector<std::uint8_t> bytes(plain.begin(), plain.end());
    EXPECT_EQ(detail::base64(bytes), coded) << plain;
  }
  std::vector<std::uint8_t> all(256);
  for (int k = 0; k < 256; ++k) all[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(k);
  EXPECT_EQ(unbase64(detail::base64(all)), all);
}

TEST(Encode, VarintAndZigzagKnownValuesAndRoundTrip) {
  EXPECT_EQ(detail::zigzag(0), 0u);
  EXPECT_EQ(detail::zigzag(-1), 1u);
  EXPECT_EQ(detail::zigzag(1), 2u);
  EXPECT_EQ(detail::zigzag(-2), 3u);
  std::vector<std::uint8_t> b;
  detail::put_varint(b, 300);
  EXPECT_EQ(b, (std::vector<std::uint8_t>{0xac, 0x02}));
  std::mt19937_64 rng(test_seed());
  std::vector<std::int64_t> values = {0, 1, -1, INT64_MAX, INT64_MIN, 1LL << 40, -(1LL << 53)};
  for (int k = 0; k < 2000; ++k) values.push_back(static_cast<std::int64_t>(rng()) >> (rng() % 64));
  b.clear();
  for (auto v : values) detail::put_varint(b, detail::zigzag(v));
  std::size_t pos = 0;
  for (auto v : values) EXPECT_EQ(detail::unzigzag(detail::get_varint(b, pos)), v);
  EXPECT_EQ(pos, b.size());
  EXPECT_THROW(detail::get_varint(b, pos), std::out_of_range);
}

TEST(Encode, Delta2RoundTripsAndIsSmallOnSmoothSeries) {
  std::mt19937_64 rng(test_seed());
  std::uniform_int_distribution<std::int64_t> u(-5'000'000, 5'000'000);
  std::vector<std::int64_t> noisy(500);
  for (auto& v : noisy) v = u(rng);
  std::vector<std::uint8_t> b;
  detail::put_delta2(b, noisy);
  std::size_t pos = 0;
  EXPECT_EQ(detail::get_delta2(b, pos, noisy.size()), noisy);
  // Constant velocity (0.3 m per step in micrometres): every residual after the first two is 0.
  std::vector<std::int64_t> line(1000);
  for (std::size_t k = 0; k < line.size(); ++k) line[k] = 1'234'567 + 300'000 * static_cast<std::int64_t>(k);
  b.clear();
  detail::put_delta2(b, line);
  EXPECT_LE(b.size(), line.size() + 8);
  pos = 0;
  EXPECT_EQ(detail::get_delta2(b, pos, line.size()), line);
}

TEST(RunFolder, ReadsTheMicrometresTrajectoryCsvWrote) {
  const Folder f("read");
  const RunData run = read_run(f.dir.string());
  ASSERT_EQ(run.agents, 3);
  ASSERT_EQ(run.records(), 11);
  EXPECT_TRUE(run.attitude.empty());
  EXPECT_EQ(run.plans.records(), 0);
  EXPECT_FALSE(run.summary_json.empty());
  for (int r = 0; r < run.records(); ++r)
    for (int i = 0; i < 3; ++i)
      for (int a = 0; a < 3; ++a) {
        // trajectory.csv rounds to 6 decimals: the integer read back is that rounding.
        const double x = f.tr.x(r, i)[a];
        EXPECT_NEAR(static_cast<double>(run.position_um[(static_cast<std::size_t>(r) * 3 + i) * 3 + a]), x * 1e6, 0.5 + 1e-6)
            << r << " " << i << " " << a;
      }
  EXPECT_EQ(run.status[3 * 3 + 0], 1);  // relaxed at record 3
  EXPECT_EQ(run.status[2], 3);          // uncontrolled
}

TEST(RunFolder, ErrorsNameTheFileAndLine) {
  const Folder f("errors");
  auto message = [&] {
    try {
      read_run(f.dir.string());
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::ifstream in(f.dir / "trajectory.csv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  auto write_without = [&](std::size_t skip, const std::string& replace = "") {
    std::string text;
    for (std::size_t k = 0; k < lines.size(); ++k)
      if (k != skip) text += lines[k] + "\n";
      else if (!replace.empty()) text += replace + "\n";
    f.write("trajectory.csv", text);
  };
  write_without(5);  // line 6 (record 1, agent 1) missing
  EXPECT_NE(message().find("trajectory.csv:6: agent 2 where 1 was expected"), std::string::npos) << message();
  write_without(2, "0,0.0000,1,2.0,0.0,1.0,0,0,0,hovering,1.0");
  EXPECT_NE(message().find("trajectory.csv:3: status 'hovering'"), std::string::npos) << message();
  write_without(2, "0,0.0000,1,2.0,nan,1.0,0,0,0,optimal,1.0");
  EXPECT_NE(message().find("trajectory.csv:3: column y: 'nan' is not a finite number"), std::string::npos) << message();
  f.write("trajectory.csv", "step,t,agent,x,y\n");
  EXPECT_NE(message().find("trajectory.csv:1: no column 'z'"), std::string::npos) << message();
  fs::remove(f.dir / "trajectory.csv");
  EXPECT_NE(message().find("not a run folder (no trajectory.csv"), std::string::npos) << message();
}

TEST(RunFolder, VehiclesAttitudesFollowTheRecordsSteps) {
  const Folder f("vehicles");
  std::string v = "step,t,agent,qw,qx,qy,qz\n";
  for (int k = 0; k <= 10; ++k)
    for (int i = 0; i < 3; ++i) {
      const double yaw = 0.1 * k + i;  // a rotation about z by yaw
      v += std::to_string(k) + ",0," + std::to_string(i) + "," + std::to_string(std::cos(yaw / 2)) + ",0,0," + std::to_string(std::sin(yaw / 2)) + "\n";
    }
  f.write("vehicles.csv", v);
  const RunData run = read_run(f.dir.string());
  ASSERT_EQ(run.attitude.size(), 11u * 3 * 4);
  EXPECT_NEAR(run.attitude[(5 * 3 + 2) * 4 + 3], std::sin((0.5 + 2) / 2), 1e-6);
  f.write("vehicles.csv", "step,t,agent,qw,qx,qy,qz\n0,0,0,1,0,0,0\n");
  EXPECT_THROW(read_run(f.dir.string()), std::invalid_argument);  // attitudes missing
}

TEST(Metrics, MinimumDistanceAndLongestLinkEqualBruteForce) {
  const Folder f("metrics", 40, test_seed());
  for (const bool planar : {true, false}) {
    RunData run = read_run(f.dir.string());
    run.scenario.controller.collision.plane = planar ? Plane::kXY : Plane::kXYZ;
    const RecordMetrics m = record_metrics(run);
    ASSERT_EQ(m.min_distance.size(), 40u);
    for (int r = 0; r < run.records(); ++r) {
      auto x = [&](int i) -> Eigen::Vector3d {
        const auto* p = &run.position_um[(static_cast<std::size_t>(r) * 3 + i) * 3];
        return Eigen::Vector3d(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])) * 1e-6;
      };
      double best = 1e300;
      for (int i = 0; i < 3; ++i)
        for (int j = i + 1; j < 3; ++j) {
          Eigen::Vector3d d = x(i) - x(j);
          if (planar) d.z() = 0;
          best = std::min(best, d.norm());
        }
      EXPECT_NEAR(m.min_distance[static_cast<std::size_t>(r)], best, 1e-5);
      const double longest = std::max((x(0) - x(1)).norm(), (x(1) - x(2)).norm());  // edges 0-1, 1-2
      EXPECT_NEAR(m.longest_link[static_cast<std::size_t>(r)], longest, 1e-4);
    }
  }
}

TEST(Page, PayloadDecodesToTheTrajectoryAndTheTemplateIsFilled) {
  const Folder f("page");
  // Plans: each quadcopter's Hp predictions 1 cm apart along x from its position.
  const int hp = f.sc.controller.prediction_horizon;
  {
    sim::PredictedWriter w((f.dir / "predicted.f32").string(), 3, hp, f.sc.dt);
    sim::Trajectory part;
    part.agents = 3;
    for (int r = 0; r < f.tr.records(); ++r) {
      part.step.push_back(f.tr.step[static_cast<std::size_t>(r)]);
      part.time.push_back(f.tr.time[static_cast<std::size_t>(r)]);
      std::vector<Eigen::Vector3d> pred(static_cast<std::size_t>(hp));
      for (int i = 0; i < 3; ++i) {
        part.position.push_back(f.tr.x(r, i));
        for (int s = 0; s < hp; ++s) pred[static_cast<std::size_t>(s)] = f.tr.x(r, i) + Eigen::Vector3d(0.01 * (s + 1), 0, 0);
        if (i != 2) w.on_predicted(i, r, pred);  // quadcopter 2 is uncontrolled: no plan
      }
      w.record(part);
    }
    w.finish();
  }
  const RunData run = read_run(f.dir.string());
  ASSERT_EQ(run.plans.records(), f.tr.records());
  // The uncontrolled quadcopter's prediction is its position held.
  EXPECT_FLOAT_EQ(run.plans.xyz[(static_cast<std::size_t>(4) * 3 * hp + 2 * hp + 7) * 3], static_cast<float>(f.tr.x(4, 2).x()));

  ReplayReport rep;
  const std::string page = replay_html(run, {}, &rep);
  EXPECT_TRUE(rep.plans_included);
  EXPECT_EQ(page.find("<!--FMPC:"), std::string::npos);
  EXPECT_EQ(page.find("view test </script>"), std::string::npos);  // the name cannot close a script element
  EXPECT_NE(page.find("<title>view test &lt;/script&gt; &amp; &quot;quotes&quot; - fmpc replay</title>"), std::string::npos);
  auto between = [&](const std::string& open) {
    const auto b = page.find(open) + open.size();
    return page.substr(b, page.find("</script>", b) - b);
  };
  const auto meta = nlohmann::json::parse(between(R"(<script id="fmpc-meta" type="application/json">)"));
  EXPECT_EQ(meta["name"], run.scenario.name);
  EXPECT_EQ(meta["records"], 11);
  EXPECT_EQ(meta["edges"].size(), 2u);
  const auto blob = unbase64(between(R"(<script id="fmpc-data" type="application/octet-stream">)"));
  // Positions: per quadcopter and axis, delta2 over the records, back to the exact micrometres.
  std::size_t pos = meta["blobs"]["positions"]["offset"];
  for (int i = 0; i < 3; ++i)
    for (int a = 0; a < 3; ++a) {
      const auto series = detail::get_delta2(blob, pos, 11);
      for (int r = 0; r < 11; ++r) ASSERT_EQ(series[static_cast<std::size_t>(r)], run.position_um[(static_cast<std::size_t>(r) * 3 + i) * 3 + a]);
    }
  EXPECT_EQ(pos, static_cast<std::size_t>(meta["blobs"]["positions"]["offset"]) + static_cast<std::size_t>(meta["blobs"]["positions"]["length"]));
  // Plans: quadcopter 0's first point, from record 4's position in millimetres.
  pos = meta["blobs"]["plans"]["offset"];
  const std::size_t per_record = 3 * 3 * static_cast<std::size_t>(hp);
  for (std::size_t k = 0; k < 4 * per_record; ++k) detail::get_varint(blob, pos);
  const std::int64_t um = run.position_um[(4 * 3 + 0) * 3 + 0];
  const std::int64_t base = (um < 0 ? -1 : 1) * ((std::abs(um) + 500) / 1000);
  const std::int64_t first = base + detail::unzigzag(detail::get_varint(blob, pos));
  EXPECT_EQ(first, std::llround((static_cast<double>(static_cast<float>(f.tr.x(4, 0).x() + 0.01))) * 1e3));

  ReplayOptions none;
  none.plans = "auto";
  none.plan_budget_mb = 0.0;
  replay_html(run, none, &rep);
  EXPECT_FALSE(rep.plans_included);
  EXPECT_NE(rep.plans_note.find("more than 0 MB"), std::string::npos) << rep.plans_note;
  none.plans = "sometimes";
  EXPECT_THROW(replay_html(run, none), std::invalid_argument);
  // Plans that cannot fit the budget are not even read (one byte a value at least).
  ReplayOptions tiny;
  tiny.plan_budget_mb = 1e-3;
  const RunData lean = read_run(f.dir.string(), tiny);
  EXPECT_TRUE(lean.plans.xyz.empty());
  EXPECT_NE(lean.plans_note.find("at least 0.0 MB encoded, more than 0.0 MB"), std::string::npos) << lean.plans_note;
  replay_html(lean, tiny, &rep);
  EXPECT_FALSE(rep.plans_included);
  EXPECT_EQ(rep.plans_note, lean.plans_note);
}

TEST(Predicted, PlansIntegrateAsTheControllerPredicts) {
  // Hu = 2 velocities, Hp = 4: the second is held (Eq. A.3), T = 0.5 s.
  const fs::path dir = fs::temp_directory_path() / ("fmpc_view_plan_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::PredictedWriter w((dir / "predicted.f32").string(), 1, 4, 0.5);
  const Eigen::Vector3d u[2] = {{1, 0, 0}, {0, 2, -1}};
  w.on_plan(0, 0, Eigen::Vector3d(1, 1, 1), 2, [&](int s) { return u[s]; });
  sim::Trajectory tr;
  tr.agents = 1;
  tr.step = {0};
  tr.time = {0.0};
  tr.position = {Eigen::Vector3d(1, 1, 1)};
  w.record(tr);
  w.finish();
  const auto p = sim::read_predicted((dir / "predicted.f32").string());
  const double expect[4][3] = {{1.5, 1, 1}, {1.5, 2, 0.5}, {1.5, 3, 0}, {1.5, 4, -0.5}};
  for (int t = 0; t < 4; ++t)
    for (int a = 0; a < 3; ++a) EXPECT_FLOAT_EQ(p.xyz[static_cast<std::size_t>(3 * t + a)], expect[t][a]) << t << " " << a;
  fs::remove_all(dir);
}

TEST(Predicted, UnfinishedWriterLeavesNoFile) {
  const fs::path dir = fs::temp_directory_path() / ("fmpc_view_pred_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  {
    sim::PredictedWriter w((dir / "predicted.f32").string(), 1, 2, 0.1);
    sim::Trajectory tr;
    tr.agents = 1;
    tr.step = {0};
    tr.time = {0.0};
    tr.position = {Eigen::Vector3d(1, 2, 3)};
    w.record(tr);
    EXPECT_TRUE(fs::exists(dir / "predicted.f32.tmp"));
  }
  EXPECT_FALSE(fs::exists(dir / "predicted.f32.tmp"));
  EXPECT_FALSE(fs::exists(dir / "predicted.f32"));
  fs::remove_all(dir);
}
