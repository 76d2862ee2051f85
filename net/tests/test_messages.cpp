// Conversion AgentMessage <-> AgentState_ (round trip exact), the validator's verdicts, the
// latency histogram against sorted samples, the mission commands' judge (issue 14).
#include <fmpc/net/convert.hpp>
#include <fmpc/net/inbox.hpp>
#include <fmpc/net/stats.hpp>
#include <fmpc/net/validate.hpp>
#if defined(FMPC_NET_RUNTIME)
#include <fmpc/net/mission_command.hpp>
#include <fmpc/sim/scenario.hpp>
#endif

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

namespace fmpc::net {
namespace {

AgentMessage random_message(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  AgentMessage m;
  m.id = static_cast<std::int32_t>(rng() % 100);
  m.stamp = u(rng);
  m.position = {u(rng), u(rng), u(rng)};
  m.plan_stamp = u(rng);
  m.plan_length = static_cast<std::int32_t>(rng() % (kMaxHorizon + 1));
  for (auto& p : m.plan) p = {u(rng), u(rng), u(rng)};
  return m;
}

TEST(Convert, RoundTripIsExactFieldByField) {
  const unsigned seed = 20261213;
  std::printf("seed %u\n", seed);
  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < 200; ++trial) {
    const AgentMessage a = random_message(rng);
    AgentStateMsg d{};
    to_dds(a, d);
    EXPECT_EQ(d.id, a.id);
    EXPECT_EQ(d.stamp, a.stamp);
    EXPECT_EQ(d.position.y, a.position.y());
    EXPECT_EQ(d.plan[kMaxHorizon - 1].z, a.plan[kMaxHorizon - 1].z());
    AgentMessage b;
    from_dds(d, b);
    ASSERT_EQ(b.id, a.id);
    ASSERT_EQ(b.stamp, a.stamp);
    ASSERT_EQ(b.position, a.position);
    ASSERT_EQ(b.plan_stamp, a.plan_stamp);
    ASSERT_EQ(b.plan_length, a.plan_length);
    for (int s = 0; s < kMaxHorizon; ++s) ASSERT_EQ(b.plan[s], a.plan[s]) << "plan entry " << s;
  }
}

TEST(Convert, OutOfRangePlanLengthIsKeptForTheValidator) {
  AgentStateMsg d{};
  d.plan_length = 1000;
  AgentMessage m;
  from_dds(d, m);
  EXPECT_EQ(m.plan_length, 1000);
}

class ValidatorTest : public ::testing::Test {
 protected:
  // Agent 1 of 4 receives from 0 and 2 (not from 3).
  std::vector<int> neighbours{0, 2};
  MessageValidator v{1, 4, neighbours, 0.05};
  AgentMessage msg(int id, double stamp) {
    AgentMessage m;
    m.id = id;
    m.stamp = stamp;
    m.plan_stamp = stamp;
    m.plan_length = 3;
    return m;
  }
};

TEST_F(ValidatorTest, EachRejectionIsNamedAndCounted) {
  EXPECT_EQ(v.check(msg(0, 1.0), 0, 1.0), Verdict::kAccepted);
  EXPECT_EQ(v.check(msg(7, 1.1), 7, 1.1), Verdict::kUnknownSender);
  EXPECT_EQ(v.check(msg(-1, 1.1), 0, 1.1), Verdict::kUnknownSender);
  EXPECT_EQ(v.check(msg(2, 1.1), 0, 1.1), Verdict::kWrongTopic);
  EXPECT_EQ(v.check(msg(3, 1.1), 3, 1.1), Verdict::kNotNeighbour);
  EXPECT_EQ(v.check(msg(1, 1.1), 1, 1.1), Verdict::kNotNeighbour);  // itself
  auto nan_pos = msg(0, 1.1);
  nan_pos.position.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(v.check(nan_pos, 0, 1.1), Verdict::kNonFinite);
  auto inf_plan = msg(0, 1.1);
  inf_plan.plan[2].x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(v.check(inf_plan, 0, 1.1), Verdict::kNonFinite);
  auto nan_unused = msg(0, 1.1);  // entries past plan_length are not used, so not judged
  nan_unused.plan[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(v.check(nan_unused, 0, 1.1), Verdict::kAccepted);
  auto nan_stamp = msg(0, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(v.check(nan_stamp, 0, 1.2), Verdict::kNonFinite);
  auto long_plan = msg(0, 1.2);
  long_plan.plan_length = kMaxHorizon + 1;
  EXPECT_EQ(v.check(long_plan, 0, 1.2), Verdict::kBadPlanLength);
  long_plan.plan_length = -1;
  EXPECT_EQ(v.check(long_plan, 0, 1.2), Verdict::kBadPlanLength);
  EXPECT_EQ(v.check(msg(0, 1.26), 0, 1.2), Verdict::kFuture);      // beyond 0.05 s tolerance
  EXPECT_EQ(v.check(msg(0, 1.24), 0, 1.2), Verdict::kAccepted);    // within it
  EXPECT_EQ(v.check(msg(0, 1.24), 0, 1.3), Verdict::kStale);       // duplicate
  EXPECT_EQ(v.check(msg(0, 0.5), 0, 1.3), Verdict::kStale);        // older
  EXPECT_EQ(v.check(msg(2, 0.5), 2, 1.3), Verdict::kAccepted);     // senders are independent

  const auto& c = v.counters();
  EXPECT_EQ(c.accepted(), 4);
  EXPECT_EQ(c.stale(), 2);
  EXPECT_EQ(c.by_verdict[static_cast<int>(Verdict::kUnknownSender)], 2);
  EXPECT_EQ(c.by_verdict[static_cast<int>(Verdict::kNonFinite)], 3);
  EXPECT_EQ(c.by_verdict[static_cast<int>(Verdict::kBadPlanLength)], 2);
  EXPECT_EQ(c.invalid(), 2 + 1 + 2 + 3 + 2 + 1);
}

TEST_F(ValidatorTest, RejectedMessagesLeaveTheStateUnchanged) {
  EXPECT_EQ(v.check(msg(0, 1.0), 0, 1.0), Verdict::kAccepted);
  EXPECT_EQ(v.check(msg(0, 100.0), 0, 1.0), Verdict::kFuture);  // must not raise the last stamp
  EXPECT_EQ(v.last_stamp(0), 1.0);
  EXPECT_EQ(v.check(msg(0, 1.1), 0, 1.1), Verdict::kAccepted);
}

// The lockstep start-up race (docs/dds.md): the reader of a neighbour's states receives that
// neighbour's first state, as history, after its next one, live. Agent 1 receives from 2 (a
// hovering anchor, T = 0.1: its first state stamped -T). The order of the agent's ingest path:
// validate against the inbox's floor, insert, and at step k wait for the state stamped (k-1) T,
// release(kT) what is usable (lockstep: from stamp + T), hand `latest` to the controller.
TEST_F(ValidatorTest, LockstepHandsAStateArrivingAfterANewerOneToTheControllerInItsTurn) {
  const double T = 0.1, now = 0.1;  // step 0: the world may be a step ahead
  NeighbourInbox in;
  auto offer = [&](double stamp) {
    const AgentMessage m = msg(2, stamp);
    const Verdict verdict = v.check(m, 2, now + T, in.stale_floor(m.stamp));
    if (verdict == Verdict::kAccepted) in.insert(m, m.stamp + T);
    return verdict;
  };
  EXPECT_EQ(offer(0.0), Verdict::kAccepted);  // the newer one, live
  // Step 0 needs the state stamped -T: a newer one is not it (the old wait, "newest accepted
  // >= (k-1) T", passed here and the controller then got nothing from the anchor at step 0).
  EXPECT_FALSE(in.arrived(-T));
  EXPECT_EQ(offer(-T), Verdict::kAccepted) << "the older one, history: not stale in lockstep";
  EXPECT_TRUE(in.arrived(-T));
  ASSERT_EQ(in.waiting(), 2);
  EXPECT_EQ(in.waiting_stamp(0), -T);  // in stamp order, not arrival order
  in.release(0.0);                    // step 0
  ASSERT_TRUE(in.have());
  EXPECT_EQ(in.latest().stamp, -T) << "step 0 gets the state of step -1";
  EXPECT_TRUE(in.arrived(0.0));
  in.release(T);  // step 1
  EXPECT_EQ(in.latest().stamp, 0.0);
  // What stays stale: a duplicate of a waiting state, anything not newer than the last handed over.
  EXPECT_EQ(offer(T), Verdict::kAccepted);
  EXPECT_EQ(offer(T), Verdict::kStale) << "duplicate of a waiting one";
  EXPECT_EQ(offer(0.0), Verdict::kStale) << "the one handed over";
  EXPECT_EQ(offer(-0.05), Verdict::kStale) << "older than the one handed over";
  EXPECT_EQ(v.counters().accepted(), 3);
  EXPECT_EQ(v.counters().stale(), 3);
  EXPECT_EQ(v.last_stamp(2), T);  // the newest accepted
  // The realtime rule (against the newest accepted) would have dropped the history sample:
  MessageValidator arrival{1, 4, neighbours, 0.05};
  EXPECT_EQ(arrival.check(msg(2, 0.0), 2, now + T), Verdict::kAccepted);
  EXPECT_EQ(arrival.check(msg(2, -T), 2, now + T), Verdict::kStale);
}

TEST(NeighbourInbox, AnyArrivalOrderIsHandedOverInStampOrderAndOverflowDropsTheOldest) {
  const unsigned seed = 20261214;
  std::printf("seed %u\n", seed);
  std::mt19937_64 rng(seed);
  const double T = 0.1;
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 40);
    std::vector<int> order(n);
    for (int q = 0; q < n; ++q) order[q] = q;
    std::shuffle(order.begin(), order.end(), rng);
    NeighbourInbox in;
    for (int q : order) {
      AgentMessage m;
      m.id = 0;
      m.stamp = q * T;
      EXPECT_FALSE(in.insert(m, m.stamp + T));
    }
    ASSERT_EQ(in.waiting(), n);
    for (int q = 0; q < n; ++q) ASSERT_EQ(in.waiting_stamp(q), q * T) << "trial " << trial;
    // Step by step: at step k exactly the state of step k-1 is the newest handed over.
    for (int k = 1; k <= n; ++k) {
      in.release(k * T);
      ASSERT_TRUE(in.have());
      ASSERT_EQ(in.latest().stamp, (k - 1) * T);
      ASSERT_EQ(in.waiting(), n - k);
    }
  }
  NeighbourInbox full;
  AgentMessage m;
  for (int q = 0; q < NeighbourInbox::kCapacity; ++q) {
    m.stamp = q;
    ASSERT_FALSE(full.insert(m, q));
  }
  m.stamp = 1000;
  EXPECT_TRUE(full.insert(m, 1000));
  EXPECT_EQ(full.waiting(), NeighbourInbox::kCapacity);
  EXPECT_EQ(full.waiting_stamp(0), 1.0) << "the oldest went";
  EXPECT_EQ(full.waiting_stamp(NeighbourInbox::kCapacity - 1), 1000.0);
}

// Bounds of a small world: a 10 m box, |u| <= 2 m/s per axis, vehicles at most 3 m/s, 0.05 m of
// noise allowance, states older than 1 s stale, plan stamps within 0.5 s of the stamp.
MessageBounds test_bounds() {
  MessageBounds b;
  b.lo = Eigen::Vector3d::Constant(-5.0);
  b.hi = Eigen::Vector3d::Constant(5.0);
  b.v_min = Eigen::Vector3d::Constant(-2.0);
  b.v_max = Eigen::Vector3d::Constant(2.0);
  b.max_speed = 3.0;
  b.jump_margin = 0.05;
  b.max_age = 1.0;
  b.plan_skew = 0.5;
  return b;
}

AgentMessage state(int id, double stamp, const Eigen::Vector3d& x) {
  AgentMessage m;
  m.id = id;
  m.stamp = m.plan_stamp = stamp;
  m.position = x;
  m.plan_length = 3;
  return m;
}

TEST(Bounds, PhysicallyImpossibleStatesAreNamedAndTheirWriterIgnoredForAWhile) {
  const std::vector<int> nb{0};
  MessageValidator v(1, 2, nb, 0.05, test_bounds(), 2.0);
  const std::uint64_t genuine = 11, forger = 22;
  const std::int64_t s = 1000000000;  // 1 s [ns]
  EXPECT_EQ(v.check(state(0, 1.0, {0, 0, 1}), 0, 1.0, -1e9, genuine, 0), Verdict::kAccepted);
  // The issue's case: a finite but absurd state at the next stamp, written before the genuine one.
  EXPECT_EQ(v.check(state(0, 1.1, {1e300, 0, 1}), 0, 1.1, 1.0, forger, s / 10), Verdict::kOutOfBounds);
  // ... its writer is now ignored, whatever it sends, and the genuine sample of that stamp is not
  // stale behind it (the validator's state did not move).
  EXPECT_EQ(v.check(state(0, 1.2, {0, 0, 1}), 0, 1.2, 1.0, forger, s / 5), Verdict::kQuarantined);
  EXPECT_EQ(v.check(state(0, 1.1, {0.1, 0, 1}), 0, 1.1, 1.0, genuine, s / 5), Verdict::kAccepted);
  auto fast = state(0, 1.2, {0.2, 0, 1});
  fast.plan[1] = {0, 2.5, 0};  // 2.5 m/s > 2 m/s
  EXPECT_EQ(v.check(fast, 0, 1.2, 1.1, genuine + 1, s), Verdict::kTooFast);
  fast.plan[1] = {0, 2.0, 0};  // at the limit
  EXPECT_EQ(v.check(fast, 0, 1.2, 1.1, genuine, s), Verdict::kAccepted);
  // 0.4 m in 0.1 s = 4 m/s > 3 m/s + 0.05 m: a jump; 0.3 m is flyable (0.3 + 0.05 = 0.35).
  EXPECT_EQ(v.check(state(0, 1.3, {0.6, 0, 1}), 0, 1.3, 1.2, genuine + 2, s), Verdict::kJump);
  EXPECT_EQ(v.check(state(0, 1.3, {0.5, 0, 1}), 0, 1.3, 1.2, genuine, s), Verdict::kAccepted);
  auto skewed = state(0, 1.4, {0.5, 0, 1});
  skewed.plan_stamp = 0.8;  // 0.6 s before its stamp > 0.5 s
  EXPECT_EQ(v.check(skewed, 0, 1.4, 1.3, genuine + 3, s), Verdict::kStampWindow);
  // Old (older than now - 1 s) is stale, and stale does not quarantine.
  EXPECT_EQ(v.check(state(0, 1.35, {0.5, 0, 1}), 0, 2.5, 1.3, genuine + 4, s), Verdict::kStale);
  EXPECT_EQ(v.check(state(0, 1.4, {0.5, 0, 1}), 0, 1.4, 1.3, genuine + 4, s), Verdict::kAccepted);
  // The forger's quarantine ends 2 s after its sample: then it is judged again.
  EXPECT_EQ(v.check(state(0, 1.5, {0.5, 0, 1}), 0, 1.5, 1.4, forger, s / 10 + 2 * s - 1), Verdict::kQuarantined);
  EXPECT_EQ(v.check(state(0, 1.5, {0.5, 0, 1}), 0, 1.5, 1.4, forger, s / 10 + 2 * s), Verdict::kAccepted);
  const auto& c = v.counters();
  EXPECT_EQ(c.accepted(), 6);
  EXPECT_EQ(c.by_verdict[static_cast<int>(Verdict::kQuarantined)], 2);
  EXPECT_EQ(c.invalid(), 1 + 2 + 1 + 1 + 1);
  EXPECT_EQ(v.quarantine().added(), 4);  // forger, genuine + 1, + 2, + 3
}

TEST(Bounds, QuarantineKeepsTheLatestEndingWritersWhenFull) {
  Quarantine q;
  for (int w = 1; w <= Quarantine::kCapacity + 1; ++w) q.add(static_cast<std::uint64_t>(w), 100 + w);
  EXPECT_FALSE(q.holds(1, 0)) << "the entry ending first was replaced";
  for (int w = 2; w <= Quarantine::kCapacity + 1; ++w) EXPECT_TRUE(q.holds(static_cast<std::uint64_t>(w), 0)) << w;
  EXPECT_FALSE(q.holds(5, 105));  // ended
  q.add(0, 1000);                 // the unknown writer is never quarantined
  EXPECT_FALSE(q.holds(0, 0));
}

TEST(Bounds, PosesOutsideTheReceiversWindowOrFartherThanFlyableAreRejected) {
  PoseValidator v(2, 0.1, 0.05, test_bounds(), 2.0);
  const std::uint64_t world = 7, forger = 100;
  auto pose = [](int id, long step, const Eigen::Vector3d& x) {
    return PoseSample{id, step, 0.1 * static_cast<double>(step), x};
  };
  EXPECT_EQ(v.check(pose(1, 10, {0, 0, 1}), 1, -1e9, 1.0, world, 0), Verdict::kAccepted);
  // The issue's first case: one pose stamped 1000 s ahead of the receiver's clock.
  EXPECT_EQ(v.check(pose(1, 10000, {0, 0, 1}), 1, -1e9, 1.1, forger, 0), Verdict::kFuture);
  EXPECT_EQ(v.check(pose(1, 11, {0, 0, 1}), 1, -1e9, 1.1, forger, 0), Verdict::kQuarantined);
  EXPECT_EQ(v.check(pose(1, 11, {0.3, 0, 1}), 1, -1e9, 1.1, world, 0), Verdict::kAccepted);  // genuine, same stamp
  EXPECT_EQ(v.check(pose(1, 12, {0.8, 0, 1}), 1, -1e9, 1.2, world + 1, 0), Verdict::kJump);
  EXPECT_EQ(v.check(pose(1, 12, {0, 0, 9}), 1, -1e9, 1.2, world + 2, 0), Verdict::kOutOfBounds);
  EXPECT_EQ(v.check(pose(0, 12, {0, 0, 1}), 1, -1e9, 1.2, world + 3, 0), Verdict::kWrongTopic);
  PoseSample odd = pose(1, 12, {0.3, 0, 1});
  odd.stamp = 1.25;  // not step 12's time
  EXPECT_EQ(v.check(odd, 1, -1e9, 1.3, world + 4, 0), Verdict::kStampWindow);
  EXPECT_EQ(v.check(pose(1, 11, {0.3, 0, 1}), 1, -1e9, 1.2, world, 0), Verdict::kStale);
  EXPECT_EQ(v.check(pose(1, 12, {0.5, 0, 1}), 1, 1.5, 2.0, world, 0), Verdict::kStale) << "older than the window";
  EXPECT_EQ(v.check(pose(1, 12, {0.5, 0, 1}), 1, -1e9, 1.2, world, 0), Verdict::kAccepted);
  v.reject(Verdict::kStampWindow, forger + 1, 0);
  EXPECT_EQ(v.check(pose(1, 13, {0.5, 0, 1}), 1, -1e9, 1.3, forger + 1, 1), Verdict::kQuarantined);
  EXPECT_EQ(v.counters().accepted(), 3);
  EXPECT_EQ(v.counters().stale(), 2);
  EXPECT_EQ(v.counters().invalid(), 1 + 1 + 1 + 1 + 1 + 1 + 1 + 1);
}

TEST(Validator, RejectsBadSetup) {
  std::vector<int> self{1};
  EXPECT_THROW(MessageValidator(1, 4, self, 0.1), std::invalid_argument);
  std::vector<int> out{4};
  EXPECT_THROW(MessageValidator(1, 4, out, 0.1), std::invalid_argument);
}

TEST(LatencyHistogram, QuantilesMatchSortedSamplesWithinBinResolution) {
  const unsigned seed = 7;
  std::printf("seed %u\n", seed);
  std::mt19937_64 rng(seed);
  std::lognormal_distribution<double> d(std::log(300.0), 1.0);
  LatencyHistogram h;
  std::vector<double> xs;
  for (int i = 0; i < 20000; ++i) {
    xs.push_back(d(rng));
    h.record(xs.back());
  }
  std::sort(xs.begin(), xs.end());
  for (double q : {0.1, 0.5, 0.9, 0.99}) {
    const double exact = xs[static_cast<size_t>(std::ceil(q * xs.size())) - 1];
    const double rel = std::pow(10.0, 1.0 / LatencyHistogram::kPerDecade);  // one bin
    EXPECT_GT(h.quantile(q), exact / rel) << "q " << q;
    EXPECT_LT(h.quantile(q), exact * rel) << "q " << q;
  }
  EXPECT_EQ(h.count(), 20000);
  EXPECT_EQ(h.max(), xs.back());
  LatencyHistogram h2;
  h2.merge(h);
  EXPECT_EQ(h2.quantile(0.5), h.quantile(0.5));
}

#if defined(FMPC_NET_RUNTIME)
// Mission commands (issue 14): the round trip through MissionCommand_ is exact, and each way a
// command can be wrong gets its verdict (the cases built by hand from the limits: a formation of
// the wrong size or with two slots closer than D is malformed, a NaN non-finite, a goal that
// takes a slot outside the receivers' envelope out of bounds).
TEST(MissionCommands, RoundTripAndEveryWayToBeWrongIsJudged) {
  const sim::Scenario sc = sim::parse_scenario(R"(name: m
dt: 0.1
duration: 5
agents:
  - {position: [0, 0, 1], displacement: [0, 0, 0]}
  - {position: [2, 0, 1], displacement: [1, 0, 0]}
graph: complete
controller:
  collision: {safety_distance: 0.5}
mission:
  leader: {position: [0, 0, 1]}
)", "m.yaml");
  const sim::Mission mission(sc);
  MissionLimits l;
  l.agents = 2;
  l.has_leader = true;
  l.safety_distance = 0.5;
  l.planar = false;
  l.lo = Eigen::Vector3d(-10, -10, 0);
  l.hi = Eigen::Vector3d(10, 10, 5);
  sim::MissionEvent e;
  e.kind = sim::MissionEvent::Kind::kFormation;
  e.assign = sim::MissionEvent::Assign::kOptimal;
  e.formation = {{0, 0, 0}, {0, 1, 0}};
  MissionCommandMsg m{};
  to_dds(e, 3.0, m);
  const sim::MissionEvent back = from_dds(m, 3.0);
  EXPECT_EQ(back.kind, e.kind);
  EXPECT_EQ(back.assign, e.assign);
  EXPECT_EQ(back.formation, e.formation);
  EXPECT_EQ(judge(m, l, mission), Verdict::kAccepted);
  auto verdict = [&](auto&& edit) {
    MissionCommandMsg c = m;
    edit(c);
    return judge(c, l, mission);
  };
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.kind = 3; }), Verdict::kMalformed);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.assign = 2; }), Verdict::kMalformed);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.point_count = 3; }), Verdict::kMalformed);         // 2 quadcopters
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.point_count = -1; }), Verdict::kMalformed);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.point_count = 100000; }), Verdict::kMalformed);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.points[1].y = 0.4; }), Verdict::kMalformed);       // closer than D
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.points[1].x = NAN; }), Verdict::kNonFinite);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.at = INFINITY; }), Verdict::kNonFinite);
  EXPECT_EQ(verdict([](MissionCommandMsg& c) { c.points[1].y = 30; }), Verdict::kOutOfBounds);     // outside around the leader
  auto goal = [&](double x, double y, double z) {
    MissionCommandMsg c{};
    sim::MissionEvent g;
    g.kind = sim::MissionEvent::Kind::kGoal;
    g.points = {Eigen::Vector3d(x, y, z)};
    to_dds(g, -1.0, c);
    return c;
  };
  EXPECT_EQ(judge(goal(3, 3, 1), l, mission), Verdict::kAccepted);
  EXPECT_EQ(judge(goal(9.5, 3, 1), l, mission), Verdict::kOutOfBounds);  // slot 1 (d = +1 m in x) at 10.5
  MissionCommandMsg two = goal(3, 3, 1);
  two.point_count = 2;
  EXPECT_EQ(judge(two, l, mission), Verdict::kMalformed);  // a goal is one point
  MissionCommandMsg with_assign = goal(3, 3, 1);
  with_assign.assign = 1;
  EXPECT_EQ(judge(with_assign, l, mission), Verdict::kMalformed);
  MissionLimits no_leader = l;
  no_leader.has_leader = false;
  EXPECT_EQ(judge(goal(3, 3, 1), no_leader, mission), Verdict::kMalformed);  // no leader to move
}
#endif

}  // namespace
}  // namespace fmpc::net
