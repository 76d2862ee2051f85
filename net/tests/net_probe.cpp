// Test participant of the security tests: an outsider that tries to read and write a run's
// topics. It creates a writer on rt/fmpc/agent2/state, a reader on rt/fmpc/agent1/state (another
// topic: its own writer does not match its own reader) and one on rt/fmpc/agent1/pose, writes one
// forged state of agent 2 (transient-local: any reader that ever matched the writer would get it), and takes whatever arrives until SIGTERM. Then it prints one JSON
// line: whether each entity could be created, the cumulative matched counts (total_count: 0 means
// "never matched anyone") and the samples received.
//
// Usage: net_probe DOMAIN PARTITION OUT_FILE [KEYSTORE ENCLAVE]   (no keystore: plain DDS)
#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/topics.hpp>

#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

namespace {
std::atomic<bool> g_stop{false};
void on_term(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  using namespace fmpc::net;
  if (argc != 4 && argc != 6) return 2;
  signal(SIGTERM, on_term);
  DdsOptions o;
  o.domain = std::atoi(argv[1]);
  o.partition = argv[2];
  const std::string out = argv[3];
  if (argc == 6) {
    o.keystore = argv[4];
    o.enclave = argv[5];
  }
  Participant p(o);
  std::unique_ptr<Writer<AgentStateMsg>> w;
  std::unique_ptr<Reader<AgentStateMsg>> r;
  std::unique_ptr<Reader<PoseMsg>> pose;
  std::string errors;
  try {
    w = std::make_unique<Writer<AgentStateMsg>>(p, state_topic(2), kStateQos);
  } catch (const std::exception& e) {
    errors += std::string(e.what()) + "; ";
  }
  try {
    r = std::make_unique<Reader<AgentStateMsg>>(p, state_topic(1), kStateQos);
  } catch (const std::exception& e) {
    errors += std::string(e.what()) + "; ";
  }
  try {
    pose = std::make_unique<Reader<PoseMsg>>(p, pose_topic(1), kPoseQos);
  } catch (const std::exception& e) {
    errors += std::string(e.what()) + "; ";
  }
  // A forged state that, if delivered, would be accepted by the validators and move agent 1's
  // neighbours' view of it: a current-looking stamp, a plausible position, a plan at full speed.
  if (w) {
    fmpc::AgentMessage m;
    m.id = 2;
    m.stamp = m.plan_stamp = 0.0;
    m.position = {0.5, 0.5, 1.0};
    m.plan_length = 10;
    for (auto& u : m.plan) u = {1.0, 0.0, 0.0};
    AgentStateMsg d{};
    to_dds(m, d);
    w->write(d);
  }
  WaitSet ws(p);
  if (r) ws.attach(r->condition());
  if (pose) ws.attach(pose->condition());
  long states = 0, poses = 0;
  while (!g_stop) {
    ws.wait(DDS_MSECS(50));  // a bounded wait: SIGTERM is noticed within it
    if (r) states += r->take([](const AgentStateMsg&, const dds_sample_info_t&) {});
    if (pose) poses += pose->take([](const PoseMsg&, const dds_sample_info_t&) {});
  }
  dds_publication_matched_status_t pm{};
  dds_subscription_matched_status_t sm{}, pm2{};
  if (w) dds_get_publication_matched_status(w->get(), &pm);
  if (r) dds_get_subscription_matched_status(r->get(), &sm);
  if (pose) dds_get_subscription_matched_status(pose->get(), &pm2);
  FILE* f = std::fopen(out.c_str(), "w");
  if (!f) return 3;
  std::fprintf(f,
               "{\"writer_created\": %s, \"reader_created\": %s, \"pose_reader_created\": %s, "
               "\"writer_matched_total\": %u, \"reader_matched_total\": %u, \"pose_reader_matched_total\": %u, "
               "\"states_received\": %ld, \"poses_received\": %ld, \"errors\": \"%s\"}\n",
               w ? "true" : "false", r ? "true" : "false", pose ? "true" : "false", pm.total_count, sm.total_count,
               pm2.total_count, states, poses, errors.c_str());
  std::fclose(f);
  return 0;
}
