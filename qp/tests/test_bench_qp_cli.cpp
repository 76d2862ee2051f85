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

TEST(BenchQpCommand, SolvesAFileAndWritesJson) {
  const fs::path dir = fs::temp_directory_path() / ("fmpc_bench_qp_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::mt19937_64 rng(test_seed(31));
  std::vector<double> objectives;
  {
    std::ofstream out(dir / "qps.jsonl");
    for (int i = 0; i < 24; ++i) {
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
      r.agent = i % 3;
      r.step = i / 3;
      r.x = kp.xstar;
      r.status = "optimal";
      if (i % 4 == 0) r.name = "p" + std::to_string(i);
      write_qp(out, r);
      objectives.push_back(kp.objstar);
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

}  // namespace
}  // namespace fmpc::qp::test
