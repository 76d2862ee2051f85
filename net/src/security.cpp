#include <fmpc/net/process.hpp>
#include <fmpc/net/security.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#ifndef FMPC_DDS_SECURITY_LIBDIR
#define FMPC_DDS_SECURITY_LIBDIR ""
#endif

namespace fmpc::net {

namespace fs = std::filesystem;

namespace {

constexpr const char* kTopicPrefix = "rt/fmpc/agent";

std::string topic(int i, const char* leaf) { return kTopicPrefix + std::to_string(i) + "/" + leaf; }

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_text(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << text;
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, p);
}

//! Runs `openssl args[1...]` (args[0] is a placeholder for the program); throws with its output
//! if it fails. Output goes to a file in `scratch`.
void openssl(const fs::path& scratch, std::vector<std::string> args) {
  const std::string log = (scratch / "openssl.log").string();
  // execv needs a path: the Debian package installs /usr/bin/openssl.
  std::string exe = "/usr/bin/openssl";
  if (!fs::exists(exe))
    throw std::runtime_error("keys: /usr/bin/openssl not found (Debian package openssl; scripts/setup.sh installs it)");
  args[0] = exe;
  ChildProcess p = ChildProcess::spawn(args, false, log, log);
  p.wait(-1);
  if (p.exit_code() != 0) {
    std::string cmd;
    for (const auto& a : args) cmd += " " + a;
    throw std::runtime_error("keys:" + cmd + " failed (exit " + std::to_string(p.exit_code()) + "):\n" + read_text(log));
  }
  fs::remove(log);
}

//! A relative symlink `link` -> `target` (replacing an existing one).
void symlink_to(const fs::path& target, const fs::path& link) {
  std::error_code ec;
  fs::remove(link, ec);
  fs::create_symlink(fs::relative(target, link.parent_path()), link);
}

//! "YYYY-MM-DDTHH:MM:SS" (UTC) of now + offset.
std::string utc(std::chrono::seconds offset) {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now() + offset);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

void check_enclave_name(const std::string& e) {
  if (e.size() < 2 || e[0] != '/' || e.back() == '/' || e.find("..") != std::string::npos || e.find("//") != std::string::npos)
    throw std::invalid_argument("keys: enclave '" + e + "' must be an absolute path like /fmpc/agent0");
  for (char c : e)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '/' || c == '_' || c == '-'))
      throw std::invalid_argument("keys: enclave '" + e + "' may hold only letters, digits, '/', '_' and '-'");
}

//! The certificate subject for `openssl -subj`: CN=<enclave> with its slashes escaped.
std::string subject(const std::string& enclave) {
  std::string s = "/CN=";
  for (char c : enclave) {
    if (c == '/') s += '\\';
    s += c;
  }
  return s;
}

void sign(const fs::path& scratch, const fs::path& keystore, const fs::path& in, const fs::path& out) {
  openssl(scratch, {"", "smime", "-sign", "-text", "-in", in.string(), "-out", out.string(), "-signer",
                    (keystore / "public/permissions_ca.cert.pem").string(), "-inkey",
                    (keystore / "private/permissions_ca.key.pem").string()});
}

}  // namespace

std::string agent_enclave(int i) { return "/fmpc/agent" + std::to_string(i); }

std::vector<Grant> swarm_grants(int agents, const std::vector<int>& uncontrolled) {
  if (agents < 1 || agents > 10000) throw std::invalid_argument("keys: --agents " + std::to_string(agents) + " must be in [1, 10000]");
  std::vector<char> anchor(static_cast<size_t>(agents), 0);
  for (int j : uncontrolled) {
    if (j < 0 || j >= agents) throw std::invalid_argument("keys: uncontrolled quadcopter " + std::to_string(j) + " is not in [0, " + std::to_string(agents - 1) + "]");
    anchor[static_cast<size_t>(j)] = 1;
  }
  const std::string all_states = std::string(kTopicPrefix) + "*/state";
  const std::string all_poses = std::string(kTopicPrefix) + "*/pose";
  const std::string all_cmds = std::string(kTopicPrefix) + "*/cmd";
  const std::string mission = "rt/fmpc/mission";  // issue 14: the commander's live mission commands
  std::vector<Grant> g;
  for (int i = 0; i < agents; ++i) {
    if (anchor[static_cast<size_t>(i)]) continue;  // no process of its own
    g.push_back({agent_enclave(i), {topic(i, "state"), topic(i, "cmd")}, {all_states, all_poses, mission}});
  }
  Grant world{kWorldEnclave, {all_poses}, {all_cmds, mission}};
  for (int j = 0; j < agents; ++j)
    if (anchor[static_cast<size_t>(j)]) world.publish.push_back(topic(j, "state"));
  g.push_back(world);
  g.push_back({kLauncherEnclave, {}, {all_poses}});
  g.push_back({kCommanderEnclave,
               {mission, "ros_discovery_info", "rt/rosout", "rt/parameter_events"},
               {"rt/fmpc/*", "ros_discovery_info", "rt/parameter_events"}});
  return g;
}

std::string governance_xml() {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<!-- fmpc swarm governance (docs/dds.md, "Security"): SROS2's default protection. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
}

std::string permissions_xml(const Grant& grant, int days) {
  check_enclave_name(grant.enclave);
  auto topics = [](const char* what, const std::vector<std::string>& names) {
    if (names.empty()) return std::string();
    std::string s = std::string("        <") + what + ">\n          <topics>\n";
    for (const auto& n : names) s += "            <topic>" + xml_escape(n) + "</topic>\n";
    s += "          </topics>\n          <partitions><partition>*</partition></partitions>\n        </" + std::string(what) + ">\n";
    return s;
  };
  std::string x = R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
)";
  x += "    <grant name=\"" + xml_escape(grant.enclave) + "\">\n";
  x += "      <subject_name>CN=" + xml_escape(grant.enclave) + "</subject_name>\n";
  x += "      <validity><not_before>" + utc(std::chrono::hours(-1)) + "</not_before><not_after>" +
       utc(std::chrono::hours(24) * days) + "</not_after></validity>\n";
  x += "      <allow_rule>\n        <domains><id_range><min>0</min><max>230</max></id_range></domains>\n";
  x += topics("publish", grant.publish);
  x += topics("subscribe", grant.subscribe);
  x += "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return x;
}

void keys_init(const std::string& dir_in, int days) {
  if (days < 1) throw std::invalid_argument("keys init: --days " + std::to_string(days) + " must be positive");
  const fs::path dir = fs::absolute(dir_in);
  if (fs::exists(dir / "public/ca.cert.pem") || fs::exists(dir / "private/ca.key.pem"))
    throw std::invalid_argument("keys init: " + dir.string() + " already holds a keystore (public/ca.cert.pem)");
  fs::create_directories(dir / "public");
  fs::create_directories(dir / "private");
  fs::create_directories(dir / "enclaves");
  fs::permissions(dir / "private", fs::perms::owner_all, fs::perm_options::replace);
  const fs::path key = dir / "private/ca.key.pem", cert = dir / "public/ca.cert.pem";
  openssl(dir, {"", "ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", key.string()});
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
  openssl(dir, {"", "req", "-new", "-x509", "-sha256", "-key", key.string(), "-out", cert.string(), "-days",
                std::to_string(days), "-subj", "/CN=fmpc swarm CA"});
  for (const char* role : {"identity_ca", "permissions_ca"}) {
    symlink_to(cert, dir / "public" / (std::string(role) + ".cert.pem"));
    symlink_to(key, dir / "private" / (std::string(role) + ".key.pem"));
  }
  write_text(dir / "enclaves/governance.xml", governance_xml());
  sign(dir, dir, dir / "enclaves/governance.xml", dir / "enclaves/governance.p7s");
}

void keys_add(const std::string& dir_in, const std::vector<Grant>& grants, int days) {
  if (days < 1) throw std::invalid_argument("keys add: --days " + std::to_string(days) + " must be positive");
  const fs::path dir = fs::absolute(dir_in);
  for (const char* f : {"public/ca.cert.pem", "private/ca.key.pem", "enclaves/governance.p7s"})
    if (!fs::exists(dir / f))
      throw std::invalid_argument("keys add: " + (dir / f).string() + " missing (run `fmpc keys init " + dir_in + "` first)");
  std::vector<std::string> docs;  // every document first: bad input writes nothing
  for (const auto& g : grants) docs.push_back(permissions_xml(g, days));
  std::mt19937_64 rng(std::random_device{}());
  for (size_t q = 0; q < grants.size(); ++q) {
    const Grant& g = grants[q];
    const fs::path e = enclave_directory(dir.string(), g.enclave);
    fs::create_directories(e);
    const fs::path key = e / "key.pem", csr = e / "cert.csr", cert = e / "cert.pem";
    openssl(e, {"", "ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", key.string()});
    fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write, fs::perm_options::replace);
    openssl(e, {"", "req", "-new", "-sha256", "-key", key.string(), "-subj", subject(g.enclave), "-out", csr.string()});
    openssl(e, {"", "x509", "-req", "-sha256", "-in", csr.string(), "-CA", (dir / "public/identity_ca.cert.pem").string(),
                "-CAkey", (dir / "private/identity_ca.key.pem").string(), "-set_serial",
                std::to_string(rng() >> 2), "-days", std::to_string(days), "-out", cert.string()});
    fs::remove(csr);
    symlink_to(dir / "public/identity_ca.cert.pem", e / "identity_ca.cert.pem");
    symlink_to(dir / "public/permissions_ca.cert.pem", e / "permissions_ca.cert.pem");
    symlink_to(dir / "enclaves/governance.p7s", e / "governance.p7s");
    write_text(e / "permissions.xml", docs[q]);
    sign(e, dir, e / "permissions.xml", e / "permissions.p7s");
  }
}

std::string enclave_directory(const std::string& keystore, const std::string& enclave) {
  check_enclave_name(enclave);
  return (fs::absolute(keystore) / "enclaves" / enclave.substr(1)).string();
}

std::string security_config(const std::string& keystore, const std::string& enclave) {
  const fs::path e = enclave_directory(keystore, enclave);
  auto uri = [&](const char* name) {
    const fs::path p = e / name;
    if (!fs::exists(p))
      throw std::invalid_argument("--secure: " + p.string() + " missing (make it with `fmpc keys add " + keystore + " ...`)");
    return "file:" + xml_escape(p.string());
  };
  const std::string libdir = FMPC_DDS_SECURITY_LIBDIR;
  auto library = [&](const char* name, const char* init, const char* fini) {
    // Debian keeps the plugins out of the linker's path (in libddsc0debian/): a full path there.
    const std::string path = libdir.empty() ? std::string("dds_security_") + name
                                            : libdir + "/libdds_security_" + name + ".so";
    return std::string("<Library path=\"") + path + "\" initFunction=\"" + init + "\" finalizeFunction=\"" + fini + "\"/>";
  };
  std::string x = "<Security><Authentication>";
  x += library("auth", "init_authentication", "finalize_authentication");
  x += "<IdentityCA>" + uri("identity_ca.cert.pem") + "</IdentityCA>";
  x += "<IdentityCertificate>" + uri("cert.pem") + "</IdentityCertificate>";
  x += "<PrivateKey>" + uri("key.pem") + "</PrivateKey>";
  x += "</Authentication><Cryptographic>";
  x += library("crypto", "init_crypto", "finalize_crypto");
  x += "</Cryptographic><AccessControl>";
  x += library("ac", "init_access_control", "finalize_access_control");
  x += "<PermissionsCA>" + uri("permissions_ca.cert.pem") + "</PermissionsCA>";
  x += "<Governance>" + uri("governance.p7s") + "</Governance>";
  x += "<Permissions>" + uri("permissions.p7s") + "</Permissions>";
  x += "</AccessControl></Security>";
  return x;
}

}  // namespace fmpc::net
