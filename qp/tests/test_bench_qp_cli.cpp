// Runs the `fmpc bench qp` command on a generated file of QPs whose optima are known by
// construction, and checks its JSON output entry by entry; and its exit status on bad input.
#include <fmpc/qp/qp_io.hpp>

#include "qp_oracle.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

#ifndef FMPC_EXE
#error "FMPC_EXE (path of the fmpc executable) must be defined"
#endif

namespace fmpc::qp::test {
namespace {

namespace fs = std::filesystem;

int run(const std::string& command) {
  const int rc = std::system(command.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

//! QP i of the generated files: known optimum by construction, 3..12 variables, 2..14 rows.
QpRecord known_record(int i, std::mt19937_64& rng, double* objective = nullptr) {
  KnownOptions o;
  o.n = 3 + i % 10;
  o.m = 2 + 2 * (i % 7);
  o.active_fraction = 0.5;
  const KnownProblem kp = known_problem(o, rng);
  QpRecord r;
  r.H = kp.p.H;
  r.f = kp.p.f;
  r.lb = kp.p.lb;
  r.ub = kp.p.ub;
  r.A = kp.p.A;
  r.b = kp.p.b;
  r.x = kp.xstar;
  if (objective) *objective = kp.objstar;
  return r;
}

TEST(BenchQpCommand, SolvesAFileAndWritesJson) {
  const fs::path dir = fs::temp_directory_path() / ("fmpc_bench_qp_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 rng(test_seed(31));
  std::vector<double> objectives;
  {
    std::ofstream out(dir / "qps.jsonl");
    for (int i = 0; i < 24; ++i) {
      double objective = 0.0;
      QpRecord r = known_record(i, rng, &objective);
      r.agent = i % 3;
      r.step = i / 3;
      r.status = "optimal";
      if (i % 4 == 0) r.name = std::string("p").append(std::to_string(i));
      write_qp(out, r);
      objectives.push_back(objective);
    }
    // A QP from elsewhere: no agent or step, unknown keys, infeasible.
    out << R"({"n":1,"m":2,"H":[1],"f":[0],"lb":[null],"ub":[null],"A":[1,-1],"b":[-1,-1],"origin":"hand"})" << "\n";
  }
  const std::string exe = FMPC_EXE;
  const fs::path json = dir / "out.json";
  ASSERT_EQ(run(exe + " bench qp " + (dir / "qps.jsonl").string() + " --reps 3 --json " + json.string() + " > " +
                (dir / "stdout.txt").string()),
            0);
  const std::string text = slurp(dir / "stdout.txt");
  EXPECT_NE(text.find("cold solve [us]: median"), std::string::npos) << text;
  EXPECT_NE(text.find("warm solve [us]: median"), std::string::npos) << text;
  EXPECT_NE(text.find("largest KKT residual"), std::string::npos) << text;
  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  const auto& problems = j.at("problems");
  ASSERT_EQ(problems.size(), 25u);
  for (size_t i = 0; i < 24; ++i) {
    const auto& e = problems[i];
    EXPECT_EQ(e.at("index").get<size_t>(), i);
    EXPECT_EQ(e.at("status").get<std::string>(), "optimal");
    EXPECT_NEAR(e.at("objective").get<double>(), objectives[i], 1e-8 * (1.0 + std::abs(objectives[i])));
    EXPECT_LT(e.at("kkt").get<double>(), 1e-9);
    EXPECT_GT(e.at("cold_us").get<double>(), 0.0);
    EXPECT_GT(e.at("warm_us").get<double>(), 0.0);
    EXPECT_EQ(e.at("x").size(), static_cast<size_t>(3 + i % 10));
    if (i % 4 == 0) {
      EXPECT_EQ(e.at("name").get<std::string>(), "p" + std::to_string(i));
    } else {
      EXPECT_TRUE(e.at("name").is_null());
    }
  }
  EXPECT_EQ(problems[24].at("status").get<std::string>(), "infeasible");
  // Bad input: exit status 2 and a message naming the file, line and key.
  {
    std::ofstream bad(dir / "bad.jsonl");
    bad << R"({"n":1,"m":0,"H":[2],"f":[1],"lb":[0],"ub":[1]})" << "\n"
        << R"({"n":2,"m":0,"H":[2],"f":[1,1],"lb":[0,0],"ub":[1,1]})" << "\n";
  }
  EXPECT_EQ(run(exe + " bench qp " + (dir / "bad.jsonl").string() + " 2> " + (dir / "stderr.txt").string()), 2);
  const std::string err = slurp(dir / "stderr.txt");
  EXPECT_NE(err.find("bad.jsonl:2: key 'H'"), std::string::npos) << err;
  EXPECT_EQ(run(exe + " bench qp " + (dir / "qps.jsonl").string() + " --reps 0 2> /dev/null"), 2);
  fs::remove_all(dir);
}


TEST(BenchQpCommand, ComparesWithAnotherSolversResults) {
  const fs::path dir = fs::temp_directory_path() / ("fmpc_bench_qp_cmp_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 rng(test_seed(37));
  {
    std::ofstream out(dir / "qps.jsonl");
    for (int i = 0; i < 24; ++i) {
      QpRecord r = known_record(i, rng);
      r.x.reset();  // a file without solutions
      write_qp(out, r);
    }
    out << R"({"n":1,"m":2,"H":[1],"f":[0],"lb":[null],"ub":[null],"A":[1,-1],"b":[-1,-1]})" << "\n";
  }
  const std::string exe = FMPC_EXE;
  ASSERT_EQ(run(exe + " bench qp " + (dir / "qps.jsonl").string() + " --reps 3 --json " + (dir / "out.json").string() +
                " > /dev/null"),
            0);
  const nlohmann::json j = nlohmann::json::parse(slurp(dir / "out.json"));
  // --compare: "another solver" made from our own results, 10^4 times as slow on every QP (our
  // times are measured again, so the ratios are about 1e-4, printed 0.00), one x moved by 1 (a
  // worse objective or a violated row: a wrong "optimal"), one iteration limit: it solved 23 of
  // 25 (the infeasible QP included), one wrong.
  {
    nlohmann::json other = j;
    for (auto& e : other["problems"]) {
      e["cold_us"] = 1e4 * e["cold_us"].get<double>();
      e["warm_us"] = 1e4 * e["warm_us"].get<double>();
    }
    other["problems"][3]["x"][0] = other["problems"][3]["x"][0].get<double>() + 1.0;
    other["problems"][8]["status"] = "iteration_limit";
    std::ofstream(dir / "other.json") << other.dump();
  }
  ASSERT_EQ(run(exe + " bench qp " + (dir / "qps.jsonl").string() + " --reps 3 --compare " +
                (dir / "other.json").string() + " > " + (dir / "compare.txt").string()),
            0);
  const std::string cmp = slurp(dir / "compare.txt");
  EXPECT_NE(cmp.find("all          cold: ours/other 0.00"), std::string::npos) << cmp;
  EXPECT_NE(cmp.find("solved at 1e-9: ours 25/25, other 23/25; other \"optimal\" but wrong (beyond 1e-6): 1"),
            std::string::npos)
      << cmp;
  {
    nlohmann::json shorter = j;
    shorter["problems"].erase(0);
    std::ofstream(dir / "short.json") << shorter.dump();
  }
  EXPECT_EQ(run(exe + " bench qp " + (dir / "qps.jsonl").string() + " --compare " + (dir / "short.json").string() +
                " > /dev/null 2> " + (dir / "stderr.txt").string()),
            2);
  EXPECT_NE(slurp(dir / "stderr.txt").find("short.json: key 'problems': 24 entries, the QP file has 25"),
            std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace fmpc::qp::test
