#include <fmpc/net/config.hpp>
#include <fmpc/net/security.hpp>

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace fmpc::net {

void DdsOptions::validate() const {
  // Cyclone's port mapping: 7400 + 250 * domain + ... must stay below 65536.
  if (domain < 0 || domain > 230)
    throw std::invalid_argument("dds.domain: " + std::to_string(domain) + " must be in [0, 230]");
  if (max_participant_index < 10 || max_participant_index > 119)
    throw std::invalid_argument("dds.max_participant_index: " + std::to_string(max_participant_index) +
                                " must be in [10, 119]");
  if (!(lease_duration >= 0.2 && lease_duration <= 3600))
    throw std::invalid_argument("dds.lease_duration: " + std::to_string(lease_duration) + " must be in [0.2, 3600] s");
  auto xml_safe = [](const std::string& v, const char* field) {
    if (v.empty() || v.find_first_of("<>&\"' ,") != std::string::npos)
      throw std::invalid_argument(std::string(field) + ": '" + v + "' must be non-empty, without <>&\"' , or spaces");
  };
  xml_safe(interface, "dds.interface");
  if (keystore.find_first_of(",<>&\"") != std::string::npos)  // it goes into a comma-separated configuration
    throw std::invalid_argument("--secure: keystore path '" + keystore + "' must not contain , < > & or \"");
  for (const auto& a : peers) xml_safe(a, "dds.peers");
  for (char c : partition)
    if (c == '<' || c == '>' || c == '&' || c == '"' || c == '*' || c == '?')
      throw std::invalid_argument("dds.partition: '" + partition + "' must not contain <>&\"*?");
}

namespace {
std::string builtin_config(const DdsOptions& o) {
  std::string peers;
  for (const auto& a : o.peers.empty() ? std::vector<std::string>{"127.0.0.1"} : o.peers) peers += "<Peer address=\"" + a + "\"/>";
  std::string xml =
      "<CycloneDDS><Domain id=\"any\">"
      "<General>"
      "<Interfaces><NetworkInterface name=\"" + o.interface + "\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast>"
      "</General>"
      "<Discovery>"
      "<ParticipantIndex>auto</ParticipantIndex>"
      "<MaxAutoParticipantIndex>" + std::to_string(o.max_participant_index) + "</MaxAutoParticipantIndex>"
      "<Peers>" + peers + "</Peers>"
      "<LeaseDuration>" + std::to_string(static_cast<int>(o.lease_duration * 1000)) + " ms</LeaseDuration>"
      "</Discovery>";
  if (!o.trace_file.empty())
    xml += "<Tracing><Category>config,info</Category><OutputFile>" + o.trace_file + "</OutputFile></Tracing>";
  xml += "</Domain></CycloneDDS>";
  return xml;
}
}  // namespace

std::string cyclone_config(const DdsOptions& o) {
  std::string c = o.config.empty() ? builtin_config(o) : o.config;
  if (!o.keystore.empty())
    c += ",<CycloneDDS><Domain id=\"any\">" + security_config(o.keystore, o.enclave) + "</Domain></CycloneDDS>";
  return c;
}

DdsOptions with_environment(DdsOptions o) {
  if (o.config.empty())
    if (const char* env = std::getenv("FMPC_DDS_CONFIG"); env != nullptr && *env != '\0') o.config = env;
  return o;
}

}  // namespace fmpc::net
