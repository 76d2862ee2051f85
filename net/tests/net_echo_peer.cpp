// Test peer process: takes AgentState_ samples from rt/fmpc/test/ping, validates them as agent 1
// receiving from agent 0, and echoes the accepted ones (converted through fmpc::AgentMessage) on
// rt/fmpc/test/pong. Exits 0 after `count` samples, 3 on timeout. Usage: DOMAIN PARTITION COUNT
#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/topics.hpp>
#include <fmpc/net/validate.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

// Deeper than the samples sent in one burst: a keep-last reader history must not overwrite any.
constexpr fmpc::net::TopicQos kTestQos{true, 64, true};

int main(int argc, char** argv) {
  using namespace fmpc::net;
  if (argc != 4) return 2;
  DdsOptions o;
  o.domain = std::atoi(argv[1]);
  o.partition = argv[2];
  const int count = std::atoi(argv[3]);
  Participant p(o);
  Reader<AgentStateMsg> ping(p, "rt/fmpc/test/ping", kTestQos);
  Writer<AgentStateMsg> pong(p, "rt/fmpc/test/pong", kTestQos);
  if (!pong.wait_matched(1, 30.0)) return 3;
  const std::vector<int> neighbours{0};
  MessageValidator validator(1, 2, neighbours, 0.0);
  WaitSet ws(p);
  ws.attach(ping.condition());
  int seen = 0;
  const dds_time_t deadline = dds_time() + DDS_SECS(30);
  fmpc::AgentMessage m;
  AgentStateMsg out{};
  while (seen < count) {
    if (dds_time() > deadline) return 3;
    ws.wait_until(deadline);
    ping.take([&](const AgentStateMsg& s, const dds_sample_info_t&) {
      ++seen;
      from_dds(s, m);
      if (validator.check(m, 0, 1e9) != Verdict::kAccepted) return;
      to_dds(m, out);
      pong.write(out);
    });
  }
  // Wait until the echoes are acknowledged before leaving (reliable, so no sample is lost).
  dds_wait_for_acks(pong.get(), DDS_SECS(10));
  std::printf("peer: %d seen, %lld accepted, %lld invalid, %lld stale\n", seen,
              static_cast<long long>(validator.counters().accepted()),
              static_cast<long long>(validator.counters().invalid()),
              static_cast<long long>(validator.counters().stale()));
  return 0;
}
