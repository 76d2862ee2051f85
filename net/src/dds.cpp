#include <fmpc/net/dds.hpp>

namespace fmpc::net {

dds_return_t check(dds_return_t rc, const std::string& what) {
  if (rc < 0) throw std::runtime_error(what + ": " + dds_strretcode(rc));
  return rc;
}

Participant::Participant(const DdsOptions& options) : options_(options) {
  options_.validate();
  const std::string xml = cyclone_config(options_);
  const auto id = static_cast<dds_domainid_t>(options_.domain);
  // The domain is created explicitly with our configuration before the participant, so neither
  // CYCLONEDDS_URI nor Cyclone's defaults (multicast on every interface) apply.
  domain_ = Entity(check(dds_create_domain(id, xml.c_str()), "dds_create_domain(" + std::to_string(options_.domain) + ")"));
  participant_ = Entity(check(dds_create_participant(id, nullptr, nullptr), "dds_create_participant"));
  Qos qos;
  if (!options_.partition.empty()) dds_qset_partition1(qos.get(), options_.partition.c_str());
  publisher_ = Entity(check(dds_create_publisher(participant_.get(), qos.get(), nullptr), "dds_create_publisher"));
  subscriber_ = Entity(check(dds_create_subscriber(participant_.get(), qos.get(), nullptr), "dds_create_subscriber"));
}

namespace detail {

dds_entity_t create_topic(const Participant& p, const dds_topic_descriptor_t* desc, const std::string& name) {
  return check(dds_create_topic(p.get(), desc, name.c_str(), nullptr, nullptr), "dds_create_topic(" + name + ")");
}

void apply(const TopicQos& q, dds_qos_t* qos) {
  dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
  dds_qset_durability(qos, q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  // What a transient-local writer keeps for readers that join later is its *durability service*
  // history in Cyclone (default KEEP_LAST 1), not its history: without this, a reader the writer
  // discovers late gets only the newest sample (DdsHistory test; the lockstep start-up race of
  // docs/dds.md). Readers ignore it.
  if (q.transient_local)
    dds_qset_durability_service(qos, 0, DDS_HISTORY_KEEP_LAST, q.depth, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED);
}

bool wait_matched(dds_entity_t e, bool writer, int n, double timeout_s) {
  auto count = [&] {
    if (writer) {
      dds_publication_matched_status_t s{};
      return dds_get_publication_matched_status(e, &s) == DDS_RETCODE_OK ? static_cast<int>(s.current_count) : -1;
    }
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(e, &s) == DDS_RETCODE_OK ? static_cast<int>(s.current_count) : -1;
  };
  const dds_time_t deadline = dds_time() + static_cast<dds_duration_t>(timeout_s * 1e9);
  Entity ws(check(dds_create_waitset(dds_get_participant(e)), "dds_create_waitset"));
  const uint32_t mask = writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS;
  uint32_t old_mask = 0;
  dds_get_status_mask(e, &old_mask);
  dds_set_status_mask(e, old_mask | mask);
  check(dds_waitset_attach(ws.get(), e, 0), "dds_waitset_attach");
  bool reached = false;
  for (;;) {
    const int c = count();  // also resets the status' changed flag
    if (c >= n) {
      reached = true;
      break;
    }
    if (c < 0 || dds_time() >= deadline) break;
    dds_waitset_wait_until(ws.get(), nullptr, 0, deadline);
  }
  dds_waitset_detach(ws.get(), e);
  dds_set_status_mask(e, old_mask);
  return reached;
}

}  // namespace detail
}  // namespace fmpc::net
