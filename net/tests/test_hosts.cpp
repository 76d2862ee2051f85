// More than one host: the world and the agents in separate network namespaces ("hosts") joined by
// a bridge the test makes itself in a namespace of its own (veth pairs host <-> switch), with
// addresses only inside those namespaces and nothing on this machine's own interfaces. Each host
// runs its processes with `ip netns exec`, Cyclone on that host's interface with multicast off and
// the other hosts as its unicast discovery peers (--interface, --peers): the recipe of docs/dds.md
// ("More than one host"). Root is needed to make namespaces; without it the test fails, saying so.
//
// Oracle: lockstep with noise off equals the in-process Simulator step for step (bit-identical),
// as the loopback run does (test_launch.cpp), so the multi-host run equals the loopback run.
#include "test_support.hpp"

#include <fmpc/net/process.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/scenario.hpp>
#include <fmpc/sim/simulator.hpp>

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace fmpc::net {
namespace {

namespace fs = std::filesystem;

constexpr const char* kIp = "/usr/sbin/ip";

//! Runs `ip args...`; returns its exit code (output into `log`).
int ip(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> argv = {kIp};
  argv.insert(argv.end(), args.begin(), args.end());
  ChildProcess p = ChildProcess::spawn(argv, false, log, log);
  p.wait(30.0);
  return p.exit_code();
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

//! Network namespaces h0..h(n-1) and a switch namespace with a bridge; deleted on destruction.
class Hosts {
 public:
  Hosts(int n, const std::string& tag, const std::string& dir) : log_(dir + "/ip.log") {
    sw_ = "fmpc-" + tag + "-sw";
    for (int i = 0; i < n; ++i) names_.push_back("fmpc-" + tag + "-h" + std::to_string(i));
    auto run = [&](const std::vector<std::string>& a) {
      if (ok_ && ip(a, log_) != 0) {
        ok_ = false;
        error_ = "ip";
        for (const auto& x : a) error_ += " " + x;
        error_ += ": " + read_text(log_);
      }
    };
    if (geteuid() != 0) {
      ok_ = false;
      error_ = "network namespaces need root (this test process runs as uid " + std::to_string(geteuid()) + ")";
      return;
    }
    run({"netns", "add", sw_});
    run({"-n", sw_, "link", "add", "br0", "type", "bridge"});
    run({"-n", sw_, "link", "set", "br0", "up"});
    for (int i = 0; i < n; ++i) {
      run({"netns", "add", names_[i]});
      const std::string port = "p" + std::to_string(i);
      run({"-n", sw_, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", names_[i]});
      run({"-n", sw_, "link", "set", port, "master", "br0", "up"});
      run({"-n", names_[i], "addr", "add", address(i) + "/24", "dev", "eth0"});
      run({"-n", names_[i], "link", "set", "eth0", "up"});
      run({"-n", names_[i], "link", "set", "lo", "up"});
    }
  }
  ~Hosts() {
    for (const auto& h : names_) ip({"netns", "del", h}, log_);  // its end of the veth pair goes with it
    ip({"netns", "del", sw_}, log_);
  }
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  const std::string& name(int i) const { return names_[i]; }
  static std::string address(int i) { return "10.77.0." + std::to_string(i + 1); }
  std::string peers() const {
    std::string s;
    for (size_t i = 0; i < names_.size(); ++i) {
      if (i > 0) s += ',';
      s += address(static_cast<int>(i));
    }
    return s;
  }

 private:
  std::string log_, sw_, error_;
  std::vector<std::string> names_;
  bool ok_ = true;
};

std::vector<std::vector<Eigen::Vector3d>> read_positions(const std::string& path, int n) {
  std::vector<std::vector<Eigen::Vector3d>> x;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    int step = 0, agent = 0;
    double a = 0, b = 0, c = 0;
    if (std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &step, &agent, &a, &b, &c) != 5) continue;
    if (static_cast<int>(x.size()) <= step) x.resize(step + 1, std::vector<Eigen::Vector3d>(n, Eigen::Vector3d::Constant(NAN)));
    x[step][agent] = {a, b, c};
  }
  return x;
}

//! The run across three hosts; `secure`: with DDS Security (a keystore made here).
void fly_across_hosts(const std::string& name, bool secure) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = 4.0;  // 41 steps
  const std::string tag = std::to_string(getpid()) + name;
  const std::string dir = (fs::temp_directory_path() / ("fmpc-hosts-" + tag)).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string scenario = dir + "/input.yaml";
  std::ofstream(scenario) << sim::write_scenario(sc);
  // host 0: the world; host 1: agents 0 and 1; host 2: agents 2 and 3.
  Hosts hosts(3, tag, dir);
  ASSERT_TRUE(hosts.ok()) << "cannot make the test's network namespaces: " << hosts.error();
  const DdsOptions o = test::unique_options(name);
  std::vector<std::string> security;
  if (secure) {
    keys_init(dir + "/keys");
    keys_add(dir + "/keys", swarm_grants(sc.size(), {}));
    security = {"--secure", dir + "/keys"};
  }
  auto on_host = [&](int h, std::vector<std::string> args, const std::string& log) {
    std::vector<std::string> argv = {kIp, "netns", "exec", hosts.name(h), FMPC_EXECUTABLE};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), {"--mode", "lockstep", "--domain", std::to_string(o.domain), "--interface", "eth0",
                             "--peers", hosts.peers()});
    argv.insert(argv.end(), security.begin(), security.end());
    std::printf("%s\n", [&] {
      std::string s;
      for (size_t q = 2; q < argv.size(); ++q) s += argv[q] + " ";
      return s;
    }().c_str());
    return ChildProcess::spawn(argv, false, log, log);
  };
  std::vector<ChildProcess> procs;
  procs.push_back(on_host(0, {"world", scenario, "--out", dir + "/out"}, dir + "/world.log"));
  for (int i = 0; i < sc.size(); ++i)
    procs.push_back(on_host(1 + i / 2, {"agent", scenario, "--id", std::to_string(i), "--stats", dir + "/agent" + std::to_string(i) + ".json"},
                            dir + "/agent" + std::to_string(i) + ".log"));
  for (size_t q = 0; q < procs.size(); ++q) {
    ASSERT_TRUE(procs[q].wait(120.0)) << "process " << q << " did not finish; logs in " << dir;
    EXPECT_EQ(procs[q].exit_code(), 0) << (q == 0 ? read_text(dir + "/world.log") : read_text(dir + "/agent" + std::to_string(q - 1) + ".log"));
  }
  const auto x = read_positions(dir + "/out/positions_exact.csv", sc.size());
  sim::Simulator s(sc);
  const sim::Trajectory& t = s.run();
  ASSERT_EQ(static_cast<int>(x.size()), t.records());
  double worst = 0.0;
  for (int k = 0; k < t.records(); ++k)
    for (int i = 0; i < sc.size(); ++i) {
      const Eigen::Vector3d& got = x[static_cast<size_t>(k)][static_cast<size_t>(i)];
      const double d = got.allFinite() ? (got - t.x(k, i)).cwiseAbs().maxCoeff() : std::numeric_limits<double>::infinity();
      ASSERT_LE(d, 1e-9) << "step " << k << " agent " << i;
      worst = std::max(worst, d);
    }
  std::printf("three hosts%s: %d steps, largest position difference to the simulator %.3g m\n", secure ? " (secure)" : "", t.records(), worst);
  fs::remove_all(dir);
}

TEST(Hosts, LockstepAcrossThreeNetworkNamespacesEqualsTheSimulator) { fly_across_hosts("hosts", false); }

TEST(Hosts, SecureLockstepAcrossThreeNetworkNamespacesEqualsTheSimulator) { fly_across_hosts("shosts", true); }

}  // namespace
}  // namespace fmpc::net
