// DDS Security (OMG DDS-Security 1.1) with Cyclone's builtin plugins (Debian's libddsc0debian ships
// libdds_security_auth, _ac and _crypto), keys kept in the ROS 2 SROS2 keystore layout so that
// ROS 2's tools (`ros2 security`, ROS_SECURITY_KEYSTORE + ROS_SECURITY_ENCLAVE) understand it:
//
//   DIR/public/ca.cert.pem             the swarm CA (self-signed, EC prime256v1, SHA-256)
//   DIR/public/identity_ca.cert.pem    -> ca.cert.pem   (one CA for identities and permissions)
//   DIR/public/permissions_ca.cert.pem -> ca.cert.pem
//   DIR/private/ca.key.pem             (mode 0600) and identity_ca / permissions_ca symlinks
//   DIR/enclaves/governance.xml, governance.p7s   (S/MIME signed by the permissions CA)
//   DIR/enclaves/<enclave>/            one per participant, e.g. enclaves/fmpc/agent3/:
//       key.pem (0600), cert.pem (subject CN=<enclave>), identity_ca.cert.pem,
//       permissions_ca.cert.pem, governance.p7s (symlinks), permissions.xml, permissions.p7s
//
// Keys are made with the openssl command-line tool (Debian's `openssl`), run as a child process.
// Everything here is setup: it allocates and throws (std::invalid_argument for bad input, naming
// the path; std::runtime_error when openssl fails, with its output).
#pragma once

#include <string>
#include <vector>

namespace fmpc::net {

//! The enclaves of the deployment (docs/dds.md, "Security").
std::string agent_enclave(int i);           //!< "/fmpc/agent<i>"
inline constexpr const char* kWorldEnclave = "/fmpc/world";
inline constexpr const char* kLauncherEnclave = "/fmpc/launcher";
inline constexpr const char* kCommanderEnclave = "/fmpc/commander";

//! What one enclave may publish and subscribe: DDS topic names or fnmatch patterns
//! (DDS-Security 9.4.1.3), in any partition, on domains 0..230.
struct Grant {
  std::string enclave;  //!< "/fmpc/agent0": the certificate's subject is CN=<enclave>
  std::vector<std::string> publish, subscribe;
};

//! The grants of a swarm of `agents` quadcopters, `uncontrolled` of which are hovering anchors
//! whose states the world publishes: agent i publishes only its own state and command and
//! subscribes to every state and pose; the world publishes every pose and the anchors' states and
//! subscribes to the commands; the launcher subscribes to poses (its clock); the commander (a
//! ground station, `fmpc command`, or a ROS 2 node) subscribes to every fmpc topic and publishes
//! the mission commands (rt/fmpc/mission, issue 14), to which every agent and the world subscribe,
//! plus ROS 2's own housekeeping topics (ros_discovery_info, rt/rosout, rt/parameter_events).
std::vector<Grant> swarm_grants(int agents, const std::vector<int>& uncontrolled);

//! The signed governance (governance.xml): every topic ("*") read- and write-access controlled,
//! data and metadata encrypted (AES-GCM), discovery and liveliness encrypted, every RTPS message
//! signed (GMAC), unauthenticated participants refused, join access controlled. SROS2's default.
std::string governance_xml();
//! The permissions document of one grant, valid from an hour ago for `days` days.
std::string permissions_xml(const Grant& grant, int days);

//! `fmpc keys init DIR`: the CA and the signed governance. DIR must not hold a keystore yet.
void keys_init(const std::string& dir, int days = 3650);
//! `fmpc keys add DIR`: one enclave per grant (key, certificate signed by the CA, signed
//! permissions); an existing enclave of that name is replaced.
void keys_add(const std::string& dir, const std::vector<Grant>& grants, int days = 3650);

//! Directory of an enclave in a keystore: DIR/enclaves/<enclave>.
std::string enclave_directory(const std::string& keystore, const std::string& enclave);
//! The Cyclone <Security> element for that enclave (file: URIs into the keystore, the plugins'
//! library paths). Throws std::invalid_argument naming a missing file.
std::string security_config(const std::string& keystore, const std::string& enclave);

}  // namespace fmpc::net
