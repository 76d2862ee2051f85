// The DDS layer on loopback: the effective Cyclone configuration (from its own trace) is
// loopback-only; a second process receives, validates and echoes samples bit-exactly.
#include "test_support.hpp"

#include <fmpc/net/convert.hpp>
#include <fmpc/net/dds.hpp>
#include <fmpc/net/process.hpp>
#include <fmpc/net/security.hpp>
#include <fmpc/net/topics.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace fmpc::net {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + "-" + std::to_string(getpid()))).string();
}

TEST(DdsConfig, EffectiveConfigurationIsLoopbackOnly) {
  // A hostile environment must not change it: CYCLONEDDS_URI asking for multicast is ignored.
  setenv("CYCLONEDDS_URI",
         "<CycloneDDS><Domain id=\"any\"><General><AllowMulticast>true</AllowMulticast></General></Domain></CycloneDDS>", 1);
  unsetenv("FMPC_DDS_CONFIG");
  DdsOptions o = with_environment(test::unique_options("config"));
  o.trace_file = temp_path("fmpc-dds-trace.log");
  {
    Participant p(o);
    Writer<AgentStateMsg> w(p, state_topic(0), kStateQos);  // an endpoint, so that it really runs
  }
  const std::string trace = read_all(o.trace_file);
  std::filesystem::remove(o.trace_file);
  ASSERT_FALSE(trace.empty()) << "no trace written";
  EXPECT_NE(trace.find("General/AllowMulticast/#text: false"), std::string::npos);
  EXPECT_NE(trace.find("selected interfaces: lo (index"), std::string::npos);
  EXPECT_NE(trace.find("ownip: udp/127.0.0.1\n"), std::string::npos);
  EXPECT_NE(trace.find("Discovery/MaxAutoParticipantIndex/#text: 100"), std::string::npos);
  // Every peer address Cyclone adds is 127.0.0.1.
  const std::regex peers("add_peer_addresses: add ([^\n]*)");
  int peer_lines = 0;
  for (auto it = std::sregex_iterator(trace.begin(), trace.end(), peers); it != std::sregex_iterator(); ++it) {
    ++peer_lines;
    const std::string list = (*it)[1];
    const std::regex addr("udp/([0-9.]+):");
    for (auto a = std::sregex_iterator(list.begin(), list.end(), addr); a != std::sregex_iterator(); ++a)
      EXPECT_EQ((*a)[1], "127.0.0.1");
  }
  EXPECT_GE(peer_lines, 1);
  // Only one interface selected.
  const auto sel = trace.find("selected interfaces: ");
  ASSERT_NE(sel, std::string::npos);
  const std::string line = trace.substr(sel, trace.find('\n', sel) - sel);
  EXPECT_EQ(line.find(','), std::string::npos) << line;
  unsetenv("CYCLONEDDS_URI");
}

TEST(DdsConfig, UserConfigurationReplacesLoopbackOnlyDeliberately) {
  DdsOptions o;
  EXPECT_NE(cyclone_config(o).find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  setenv("FMPC_DDS_CONFIG", "file:///etc/my-drones.xml", 1);
  EXPECT_EQ(cyclone_config(with_environment(o)), "file:///etc/my-drones.xml");
  unsetenv("FMPC_DDS_CONFIG");
  o.domain = 231;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

constexpr TopicQos kTestQos{true, 64, true};  // deeper than one burst of samples

//! "socket:[...]" targets among a process's descriptors (listing /proc/PID/fd).
int sockets_of(const std::string& pid) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + pid + "/fd")) {
    std::error_code ec;
    const auto target = std::filesystem::read_symlink(e.path(), ec);
    if (!ec && target.string().rfind("socket:", 0) == 0) ++n;
  }
  return n;
}

TEST(Process, ChildInheritsNoSocketOfTheParent) {
  // This process holds Cyclone's UDP sockets (a participant): the control, it does have some.
  DdsOptions o = test::unique_options("cloexec");
  Participant p(o);
  ASSERT_GT(sockets_of("self"), 0) << "expected the participant's sockets in this process";
  // A child lists its own descriptors' targets: no socket may have crossed exec.
  const std::string out = temp_path("fmpc-cloexec");
  ChildProcess c = ChildProcess::spawn({"/bin/sh", "-c", "for f in /proc/$$/fd/*; do readlink $f; done"}, false, out, out);
  ASSERT_TRUE(c.wait(30.0));
  const std::string listing = read_all(out);
  EXPECT_EQ(listing.find("socket:"), std::string::npos) << "descriptors of the child:\n" << listing;
  EXPECT_NE(listing.find(out), std::string::npos) << "its stdout is still there:\n" << listing;
  std::filesystem::remove(out);
}

//! Runs a command; returns its exit code and (in `output`) what it printed.
int run(const std::vector<std::string>& argv, std::string* output = nullptr) {
  const std::string out = temp_path("fmpc-run");
  ChildProcess c = ChildProcess::spawn(argv, false, out, out);
  c.wait(60.0);
  if (output) *output = read_all(out);
  std::filesystem::remove(out);
  return c.exit_code();
}

TEST(Security, KeystoreHasTheSros2LayoutAndDocumentsSignedByItsCa) {
  namespace fs = std::filesystem;
  const std::string ks = temp_path("fmpc-keys-layout");
  fs::remove_all(ks);
  keys_init(ks, 30);
  EXPECT_THROW(keys_init(ks), std::invalid_argument) << "a second init must not replace the CA";
  EXPECT_THROW(keys_add(ks + "-none", swarm_grants(2, {})), std::invalid_argument) << "no keystore there";
  EXPECT_THROW(keys_add(ks, {{"fmpc/no-slash", {}, {}}}), std::invalid_argument);
  EXPECT_THROW(swarm_grants(3, {3}), std::invalid_argument);
  keys_add(ks, swarm_grants(3, {2}), 30);  // quadcopter 2 hovers: no enclave; the world writes its state
  for (const char* f : {"public/ca.cert.pem", "private/ca.key.pem", "enclaves/governance.xml", "enclaves/governance.p7s"})
    EXPECT_TRUE(fs::is_regular_file(ks + "/" + f)) << f;
  for (const char* f : {"public/identity_ca.cert.pem", "public/permissions_ca.cert.pem", "private/identity_ca.key.pem"})
    EXPECT_TRUE(fs::is_symlink(ks + "/" + f)) << f;
  EXPECT_EQ(fs::status(ks + "/private/ca.key.pem").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  for (const char* e : {"/fmpc/agent0", "/fmpc/agent1", "/fmpc/world", "/fmpc/launcher", "/fmpc/commander"}) {
    const std::string d = enclave_directory(ks, e);
    for (const char* f : {"key.pem", "cert.pem", "permissions.xml", "permissions.p7s", "identity_ca.cert.pem",
                          "permissions_ca.cert.pem", "governance.p7s"})
      EXPECT_TRUE(fs::exists(d + "/" + f)) << e << " " << f;
    std::string subject;
    EXPECT_EQ(run({"/usr/bin/openssl", "x509", "-in", d + "/cert.pem", "-noout", "-subject", "-nameopt", "RFC2253"}, &subject), 0);
    EXPECT_NE(subject.find(std::string("CN=") + e), std::string::npos) << subject;
    EXPECT_EQ(run({"/usr/bin/openssl", "verify", "-CAfile", ks + "/public/identity_ca.cert.pem", d + "/cert.pem"}), 0) << e;
    // The permissions verify against the permissions CA, and say what they are for.
    std::string doc;
    EXPECT_EQ(run({"/usr/bin/openssl", "smime", "-verify", "-in", d + "/permissions.p7s", "-CAfile",
                   ks + "/public/permissions_ca.cert.pem"}, &doc), 0) << e << ": " << doc;
    EXPECT_NE(doc.find(std::string("<subject_name>CN=") + e + "</subject_name>"), std::string::npos) << doc;
  }
  EXPECT_FALSE(fs::exists(enclave_directory(ks, "/fmpc/agent2"))) << "a hovering anchor runs no process";
  const std::string agent1 = read_all(enclave_directory(ks, "/fmpc/agent1") + "/permissions.xml");
  const std::string world = read_all(enclave_directory(ks, "/fmpc/world") + "/permissions.xml");
  const auto publish = [](const std::string& doc) { return doc.substr(doc.find("<publish>"), doc.find("</publish>") - doc.find("<publish>")); };
  EXPECT_NE(publish(agent1).find("<topic>rt/fmpc/agent1/state</topic>"), std::string::npos);
  EXPECT_NE(publish(agent1).find("<topic>rt/fmpc/agent1/cmd</topic>"), std::string::npos);
  EXPECT_EQ(publish(agent1).find("agent0"), std::string::npos) << "agent 1 may publish only its own topics";
  EXPECT_NE(publish(world).find("<topic>rt/fmpc/agent2/state</topic>"), std::string::npos) << "the anchor's state";
  EXPECT_EQ(publish(world).find("agent1/state"), std::string::npos);
  std::string gov;
  EXPECT_EQ(run({"/usr/bin/openssl", "smime", "-verify", "-in", ks + "/enclaves/governance.p7s", "-CAfile",
                 ks + "/public/permissions_ca.cert.pem"}, &gov), 0) << gov;
  EXPECT_NE(gov.find("<data_protection_kind>ENCRYPT</data_protection_kind>"), std::string::npos);
  EXPECT_NE(gov.find("<allow_unauthenticated_participants>false</allow_unauthenticated_participants>"), std::string::npos);
  // The Cyclone configuration names the enclave's files, and a missing enclave is an error.
  const std::string xml = security_config(ks, "/fmpc/agent0");
  EXPECT_NE(xml.find("file:" + enclave_directory(ks, "/fmpc/agent0") + "/permissions.p7s"), std::string::npos) << xml;
  EXPECT_THROW(security_config(ks, "/fmpc/agent9"), std::invalid_argument);
  fs::remove_all(ks);
}

TEST(DdsSmoke, SecondProcessValidatesAndEchoesBitExactly) {
  const DdsOptions o = test::unique_options("smoke");
  std::printf("domain %d partition %s\n", o.domain, o.partition.c_str());
  const int valid = 15, invalid = 5;
  ChildProcess peer = ChildProcess::spawn(
      {FMPC_NET_ECHO_PEER, std::to_string(o.domain), o.partition, std::to_string(valid + invalid)}, true);
  Participant p(o);
  Writer<AgentStateMsg> ping(p, "rt/fmpc/test/ping", kTestQos);
  Reader<AgentStateMsg> pong(p, "rt/fmpc/test/pong", kTestQos);
  ASSERT_TRUE(ping.wait_matched(1, 30.0)) << "peer's reader not discovered";
  ASSERT_TRUE(pong.wait_matched(1, 30.0)) << "peer's writer not discovered";

  std::vector<AgentMessage> sent;
  AgentStateMsg d{};
  double stamp = 0.0;
  for (int k = 0; k < valid + invalid; ++k) {
    AgentMessage m;
    m.id = 0;
    m.stamp = stamp + 0.1;
    m.position = {0.1 * k, -1.0 / 3.0, std::sqrt(2.0) * k};
    m.plan_stamp = m.stamp;
    m.plan_length = 10;
    for (int s = 0; s < kMaxHorizon; ++s) m.plan[s] = {1e-7 * s, -s / 7.0, k + s / 3.0};
    if (k % 4 == 3) {  // malformed: NaN, wrong id, stale, bad length, NaN plan
      switch ((k / 4) % 5) {
        case 0: m.position.x() = std::numeric_limits<double>::quiet_NaN(); break;
        case 1: m.id = 5; break;
        case 2: m.stamp = stamp; break;
        case 3: m.plan_length = 51; break;
        case 4: m.plan[9].y() = -std::numeric_limits<double>::infinity(); break;
      }
    } else {
      stamp = m.stamp;
      sent.push_back(m);
    }
    to_dds(m, d);
    ASSERT_TRUE(ping.write(d));
  }
  ASSERT_EQ(static_cast<int>(sent.size()), valid);

  std::vector<AgentMessage> got;
  WaitSet ws(p);
  ws.attach(pong.condition());
  const dds_time_t deadline = dds_time() + DDS_SECS(30);
  while (static_cast<int>(got.size()) < valid && dds_time() < deadline) {
    ws.wait_until(deadline);
    pong.take([&](const AgentStateMsg& s, const dds_sample_info_t&) {
      AgentMessage m;
      from_dds(s, m);
      got.push_back(m);
    });
  }
  ASSERT_EQ(static_cast<int>(got.size()), valid) << "echoes missing";
  for (int k = 0; k < valid; ++k) {
    EXPECT_EQ(got[k].id, sent[k].id);
    EXPECT_EQ(got[k].stamp, sent[k].stamp);
    EXPECT_EQ(got[k].position, sent[k].position);
    EXPECT_EQ(got[k].plan_length, sent[k].plan_length);
    for (int s = 0; s < kMaxHorizon; ++s) EXPECT_EQ(got[k].plan[s], sent[k].plan[s]);
  }
  const auto st = peer.wait(30.0);
  ASSERT_TRUE(st.has_value()) << "peer did not exit";
  EXPECT_EQ(peer.exit_code(), 0);
}

TEST(DdsHistory, LateReaderReceivesTheWholeKeptHistoryNotOnlyTheLastSample) {
  // Transient-local: a reader that joins after a writer has written gets that writer's kept
  // samples (its `depth`), oldest first. Cyclone keeps, for late joiners, what the *durability
  // service* history says (default: KEEP_LAST 1), not the writer's history: unless apply() sets
  // it, a lockstep agent whose neighbour's writer discovered it late receives only that writer's
  // newest state and never the one it waits for (the lockstep start-up race, docs/dds.md).
  const DdsOptions o = test::unique_options("history");
  Participant p(o);
  Writer<AgentStateMsg> w(p, "rt/fmpc/test/history", kStateQos);
  const int written = 5;
  AgentStateMsg d{};
  for (int k = 0; k < written; ++k) {
    AgentMessage m;
    m.id = 0;
    m.stamp = m.plan_stamp = 0.1 * (k - 1);  // -T, 0, T, ...: an anchor's first states
    to_dds(m, d);
    ASSERT_TRUE(w.write(d));
  }
  // The reader joins afterwards: all of that is history for it.
  Reader<AgentStateMsg> r(p, "rt/fmpc/test/history", kStateQos);
  ASSERT_TRUE(r.wait_matched(1, 30.0));
  ASSERT_TRUE(w.wait_matched(1, 30.0));
  ASSERT_EQ(dds_wait_for_acks(w.get(), DDS_SECS(30)), DDS_RETCODE_OK);
  WaitSet ws(p);
  ws.attach(r.condition());
  std::vector<double> got;
  const double newest = 0.1 * (written - 2);
  const dds_time_t deadline = dds_time() + DDS_SECS(30);
  while ((got.empty() || got.back() < newest - 1e-12) && dds_time() < deadline) {
    ws.wait_until(deadline);
    r.take([&](const AgentStateMsg& s, const dds_sample_info_t&) { got.push_back(s.stamp); });
  }
  r.take([&](const AgentStateMsg& s, const dds_sample_info_t&) { got.push_back(s.stamp); });
  ASSERT_EQ(static_cast<int>(got.size()), written) << "history delivered to a late reader: " << got.size() << " of " << written;
  for (int k = 0; k < written; ++k) EXPECT_EQ(got[k], 0.1 * (k - 1)) << "in order, sample " << k;
}

}  // namespace
}  // namespace fmpc::net
