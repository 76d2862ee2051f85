// Steady-state swarm steps allocate nothing (STYLE.md 1, issue 4 section 4): every operator new
// of this executable is counted while a generated swarm flies.
#include <fmpc/sim/simulator.hpp>
#include <fmpc/sim/swarm.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t al) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(al);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t al) { return operator new(size, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace fmpc::sim {
namespace {

long allocations_over_steps(bool record, int threads, bool second_pass) {
  SwarmSpec spec;
  spec.agents = 200;  // > 32: the spatial grid is used; columns: the obstacle grid too
  Scenario s = make_swarm(spec);
  s.duration = 100.0;
  s.second_pass = second_pass;
  SimulatorOptions opt;
  opt.record = record;
  opt.threads = threads;
  Simulator sim(s, opt);
  for (int k = 0; k < 20; ++k) sim.step();  // warm up: buffers and controllers reach their sizes
  const long before = g_allocations.load();
  for (int k = 0; k < 50; ++k) sim.step();
  return g_allocations.load() - before;
}

TEST(SwarmAllocations, NoneInSteadyState) {
  EXPECT_EQ(allocations_over_steps(false, 1, false), 0);
  EXPECT_EQ(allocations_over_steps(true, 1, false), 0) << "recording writes into reserved buffers";
  EXPECT_EQ(allocations_over_steps(false, 2, false), 0) << "two worker threads";
  EXPECT_EQ(allocations_over_steps(false, 1, true), 0) << "second pass";
}

TEST(SwarmAllocations, CounterWorks) {
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
}

}  // namespace
}  // namespace fmpc::sim
