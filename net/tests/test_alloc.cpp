// The agent's steady-state control loop allocates nothing (STYLE.md 1; issue 6): agent 0 runs
// in this process (run_agent, its DDS participant on loopback), the world and agents 1-3 as
// child processes, over the four-quadcopter column. Every heap allocation is counted
// (fmpc::heap_count interposes the malloc family for every library and hands each call to
// alloc_hooks.c; operator new is replaced here)
// over N whole control periods, and attributed by thread and by the code that asked:
//   ours    = C++ operator new anywhere in the loop thread, and malloc called from our code (our
//             libraries, Eigen, inlined templates) or from libstdc++/libc in the loop thread;
//   Cyclone = malloc called from libddsc, in the loop thread (inside dds_take / dds_write /
//             dds_waitset_wait) or in Cyclone's own threads (receive, events) during those periods.
// Oracle: ours == 0. Cyclone's counts are printed, not asserted: they are Cyclone's design (its
// receive path and its writer history), not our loop's; docs/dds.md reports them.
#include "alloc_hooks.h"
#include "test_support.hpp"

#include <fmpc/testing/heap_count.hpp>

#include <fmpc/net/process.hpp>
#include <fmpc/net/runtime.hpp>
#include <fmpc/sim/paths.hpp>
#include <fmpc/sim/scenario.hpp>

#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <string>
#include <vector>

namespace {
std::atomic<long> g_new_loop{0}, g_new_window{0};
std::atomic<bool> g_new_window_on{false};

void count_new() {
  if (fmpc_alloc_in_loop_thread()) g_new_loop.fetch_add(1, std::memory_order_relaxed);
  else if (g_new_window_on.load(std::memory_order_relaxed)) g_new_window.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

void* operator new(std::size_t n) {
  count_new();
  if (void* p = fmpc_alloc_raw(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  count_new();
  if (void* p = fmpc_alloc_raw_aligned(static_cast<std::size_t>(a), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace fmpc::net {
namespace {

namespace fs = std::filesystem;

struct Counts {
  long c[2][3] = {};
  long new_loop = 0, new_window = 0;
  static Counts now() {
    Counts x;
    for (int t = 0; t < 2; ++t)
      for (int w = 0; w < 3; ++w) x.c[t][w] = fmpc_alloc_count(t, w);
    x.new_loop = g_new_loop.load();
    x.new_window = g_new_window.load();
    return x;
  }
  void add(const Counts& a, const Counts& b) {  // += b - a
    for (int t = 0; t < 2; ++t)
      for (int w = 0; w < 3; ++w) c[t][w] += b.c[t][w] - a.c[t][w];
    new_loop += b.new_loop - a.new_loop;
    new_window += b.new_window - a.new_window;
  }
};

//! Counts whole periods first..last (period indices of the agent's loop).
class CountingProbe final : public LoopProbe {
 public:
  CountingProbe(long first, long last) : first_(first), last_(last) {}
  void begin(long k) override {
    if (k < first_ || k > last_) return;
    start_ = Counts::now();
    fmpc_alloc_window(1);
    g_new_window_on = true;
    fmpc_alloc_loop_thread(1);
    active_ = true;
  }
  void end(long) override {
    if (!active_) return;
    fmpc_alloc_loop_thread(0);
    g_new_window_on = false;
    fmpc_alloc_window(0);
    total_.add(start_, Counts::now());
    ++periods_;
    active_ = false;
  }
  const Counts& total() const { return total_; }
  long periods() const { return periods_; }

 private:
  long first_, last_;
  bool active_ = false;
  Counts start_, total_;
  long periods_ = 0;
};

//! Agent 0 in this process, the rest as children; returns the probe's counts.
void fly(const std::string& name, TimingMode mode, double duration, double speed, CountingProbe& probe) {
  sim::Scenario sc = sim::load_scenario(sim::source_path("scenarios/gazebo_column.yaml"));
  sc.noise.position_stddev = 0.0;
  sc.duration = duration;
  sc.success.stop_when_settled = false;
  const std::string dir = (fs::temp_directory_path() / ("fmpc-alloc-" + name + "-" + std::to_string(getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string yaml = dir + "/input.yaml";
  std::ofstream(yaml) << sim::write_scenario(sc);
  const DdsOptions dds = test::unique_options("alloc-" + name);
  std::printf("%s: domain %d partition %s, logs in %s\n", name.c_str(), dds.domain, dds.partition.c_str(), dir.c_str());
  const std::vector<std::string> common = {"--mode", to_string(mode), "--domain", std::to_string(dds.domain),
                                           "--partition", dds.partition, "--speed", std::to_string(speed),
                                           "--start-timeout", "60"};
  std::vector<ChildProcess> children;  // killed and reaped by their destructors on any exit path
  std::vector<std::string> w = {FMPC_EXECUTABLE, "world", yaml, "--out", dir + "/out"};
  w.insert(w.end(), common.begin(), common.end());
  children.push_back(ChildProcess::spawn(w, false, dir + "/world.log", dir + "/world.log"));
  for (int i = 1; i < sc.size(); ++i) {
    std::vector<std::string> a = {FMPC_EXECUTABLE, "agent", yaml, "--id", std::to_string(i)};
    a.insert(a.end(), common.begin(), common.end());
    children.push_back(ChildProcess::spawn(a, false, dir + "/agent" + std::to_string(i) + ".log", dir + "/agent" + std::to_string(i) + ".log"));
  }
  RuntimeOptions o;
  o.dds = dds;
  o.mode = mode;
  o.speed = speed;
  o.start_timeout = 60;
  o.stats = dir + "/agent0.json";
  o.probe = &probe;
  EXPECT_EQ(run_agent(sc, 0, o), 0);
  for (auto& c : children) {
    EXPECT_TRUE(c.wait(30.0)) << "a child did not finish; logs in " << dir;
    EXPECT_EQ(c.exit_code(), 0) << "logs in " << dir;
  }
}

void report(const char* what, const CountingProbe& p) {
  const Counts& t = p.total();
  const double n = static_cast<double>(std::max(1L, p.periods()));
  std::printf("%s: %ld control periods counted\n", what, p.periods());
  std::printf("  ours:    operator new %ld, malloc from our code %ld, from libc/libstdc++ %ld (loop thread)\n", t.new_loop,
              t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OURS], t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OTHER]);
  std::printf("  Cyclone: %ld in the loop thread (%.2f per period: dds_write / dds_take / waitset), %ld in its own "
              "threads (%.2f per period: receive, events)\n",
              t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_CYCLONE], t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_CYCLONE] / n,
              t.c[FMPC_ALLOC_OTHER_THREADS][FMPC_ALLOC_CYCLONE], t.c[FMPC_ALLOC_OTHER_THREADS][FMPC_ALLOC_CYCLONE] / n);
  std::printf("  other threads, not Cyclone's code: malloc %ld, operator new %ld\n",
              t.c[FMPC_ALLOC_OTHER_THREADS][FMPC_ALLOC_OURS] + t.c[FMPC_ALLOC_OTHER_THREADS][FMPC_ALLOC_OTHER], t.new_window);
  unsigned long where[16];
  const int n_where = fmpc_alloc_culprits(where, 16);
  for (int i = 0; i < n_where; ++i)
    std::printf("  our malloc called from executable offset 0x%lx (addr2line -f -i -C -e net_alloc_test 0x%lx)\n", where[i], where[i]);
}

// fmpc::heap_count's interposed allocator feeds alloc_hooks.c's attribution by thread and caller.
bool hooks_ready() {
  fmpc::testing::set_heap_observer(&fmpc_alloc_note);
  return fmpc_alloc_init() != 0;
}

TEST(AgentAllocations, CountersSeeOursAndCyclonesSeparately) {
  if (!fmpc::testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  ASSERT_TRUE(hooks_ready()) << "code ranges of the executable and libddsc not found";
  const Counts a = Counts::now();
  fmpc_alloc_loop_thread(1);
  auto p = std::make_unique<int>(7);                    // operator new: ours
  Eigen::VectorXd v = Eigen::VectorXd::Constant(64, 1);  // malloc from our (inlined Eigen) code
  dds_qos_t* q = dds_create_qos();                       // malloc inside libddsc
  fmpc_alloc_loop_thread(0);
  dds_delete_qos(q);
  Counts d;
  d.add(a, Counts::now());
  EXPECT_GE(d.new_loop, 1);
  EXPECT_GE(d.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OURS], 1);
  EXPECT_GE(d.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_CYCLONE], 1);
  EXPECT_EQ(*p + static_cast<int>(v.sum()), 71);
}

TEST(AgentAllocations, NoneOfOursInTheSteadyStateLockstepLoop) {
  if (!fmpc::testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  ASSERT_TRUE(hooks_ready());
  CountingProbe probe(30, 170);  // of 201 steps (20 s)
  fly("lockstep", TimingMode::kLockstep, 20.0, 1.0, probe);
  report("lockstep", probe);
  EXPECT_EQ(probe.periods(), 141);
  const Counts& t = probe.total();
  EXPECT_EQ(t.new_loop, 0);
  EXPECT_EQ(t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OURS], 0);
  EXPECT_EQ(t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OTHER], 0);
}

TEST(AgentAllocations, NoneOfOursInTheSteadyStateRealtimeLoop) {
  if (!fmpc::testing::heap_allocations_counted()) GTEST_SKIP() << "allocator not interposed (sanitizer build)";
  ASSERT_TRUE(hooks_ready());
  CountingProbe probe(20, 130);  // ticks of 15 simulated s at 3x: 5 s of wall clock
  fly("realtime", TimingMode::kRealtime, 15.0, 3.0, probe);
  report("realtime", probe);
  EXPECT_GE(probe.periods(), 100);
  const Counts& t = probe.total();
  EXPECT_EQ(t.new_loop, 0);
  EXPECT_EQ(t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OURS], 0);
  EXPECT_EQ(t.c[FMPC_ALLOC_LOOP_THREAD][FMPC_ALLOC_OTHER], 0);
}

}  // namespace
}  // namespace fmpc::net
