// Where the DDS traffic may go. By default Cyclone DDS is pinned to the loopback interface `lo`,
// multicast is off and 127.0.0.1 is the only unicast peer: nothing leaves this host. A user flying
// real drones replaces the configuration deliberately with --dds-config or FMPC_DDS_CONFIG
// (docs/dds.md). CYCLONEDDS_URI is ignored: the configuration is handed to dds_create_domain.
#pragma once

#include <string>
#include <vector>

namespace fmpc::net {

struct DdsOptions {
  int domain = 0;                  //!< DDS domain id, 0..230 (tests use one per run)
  std::string partition;           //!< DDS partition isolating one run ("" = default partition)
  //! Cyclone configuration replacing the loopback one: XML text or file://PATH. Empty = loopback.
  //! Filled from FMPC_DDS_CONFIG by options_from_environment() if that variable is set.
  std::string config;
  //! The network interface Cyclone uses (the built-in configuration): "lo" keeps it on this host;
  //! another name (a drone's Wi-Fi, a test's network namespace) flies across hosts.
  std::string interface = "lo";
  //! Unicast discovery peers (addresses or host names; multicast stays off). Empty: 127.0.0.1.
  std::vector<std::string> peers;
  int max_participant_index = 100;  //!< Discovery/MaxAutoParticipantIndex (> 10 processes per host)
  double lease_duration = 2.0;      //!< [s] a killed process is noticed by its peers after this
  std::string trace_file;           //!< Cyclone trace (config, info categories) to this file if set
  //! DDS Security: an SROS2 keystore (security.hpp; `fmpc keys`) and this participant's enclave
  //! in it ("/fmpc/agent3"). Empty keystore: no security (plain DDS).
  std::string keystore;
  std::string enclave;

  //! Throws std::invalid_argument naming the field and the value.
  void validate() const;
};

//! The configuration handed to dds_create_domain: `options.config` if set, otherwise the
//! loopback-only configuration built from the other fields; with a keystore, followed by the
//! <Security> element of the enclave (Cyclone merges comma-separated configuration fragments).
std::string cyclone_config(const DdsOptions& options);

//! Fills `config` from FMPC_DDS_CONFIG (if set and `config` is empty) and returns options.
DdsOptions with_environment(DdsOptions options);

}  // namespace fmpc::net
