// A small C++ layer over Cyclone DDS's C API (only the C API is packaged in Debian): owning
// handles for the domain, participant, readers, writers, wait sets and guard conditions.
// Construction allocates and throws std::runtime_error naming the failed call; write(), take()
// and wait() only return codes (they run inside control loops).
#pragma once

#include <fmpc/net/config.hpp>

#include <dds/dds.h>

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

namespace fmpc::net {

//! Throws std::runtime_error("<what>: <DDS error>") when rc is a negative DDS return code.
dds_return_t check(dds_return_t rc, const std::string& what);

//! One owned DDS entity handle (deleted with its children on destruction).
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t h) : handle_(h) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : handle_(std::exchange(o.handle_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      handle_ = std::exchange(o.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void reset() {
    if (handle_ > 0) dds_delete(handle_);  // fails harmlessly if a parent was deleted first
    handle_ = 0;
  }

 private:
  dds_entity_t handle_ = 0;
};

//! Owned QoS object.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

//! Reliability, history and durability of one topic's readers and writers.
struct TopicQos {
  bool reliable = true;
  int depth = 1;               //!< KEEP_LAST depth
  bool transient_local = false;  //!< late-joining readers get the last `depth` samples
};

//! A domain (created with our configuration, see config.hpp), a participant in it, and one
//! publisher and one subscriber carrying the run's partition.
class Participant {
 public:
  explicit Participant(const DdsOptions& options);
  dds_entity_t get() const { return participant_.get(); }
  dds_entity_t publisher() const { return publisher_.get(); }
  dds_entity_t subscriber() const { return subscriber_.get(); }
  const DdsOptions& options() const { return options_; }

 private:
  DdsOptions options_;
  Entity domain_, participant_, publisher_, subscriber_;
};

//! The topic descriptor of an IDL-generated C type. Specialised in topics.hpp.
template <class T>
struct TypeSupport;

namespace detail {
dds_entity_t create_topic(const Participant& p, const dds_topic_descriptor_t* desc, const std::string& name);
void apply(const TopicQos& q, dds_qos_t* qos);
//! Blocks until matched(endpoint) >= n or timeout_s passes; waits on the endpoint's status
//! condition (publication / subscription matched). Returns whether the count was reached.
bool wait_matched(dds_entity_t endpoint, bool writer, int n, double timeout_s);
}  // namespace detail

template <class T>
class Writer {
 public:
  Writer() = default;
  Writer(const Participant& p, const std::string& topic, const TopicQos& q) {
    topic_ = Entity(detail::create_topic(p, TypeSupport<T>::descriptor(), topic));
    Qos qos;
    detail::apply(q, qos.get());
    writer_ = Entity(check(dds_create_writer(p.publisher(), topic_.get(), qos.get(), nullptr),
                           "dds_create_writer(" + topic + ")"));
  }
  //! Returns false (never throws) if DDS refused the sample.
  bool write(const T& sample) const { return dds_write(writer_.get(), &sample) == DDS_RETCODE_OK; }
  //! As write(), with the source timestamp `at` [ns, dds_time() clock]: the time the sample is
  //! of (a pose: when it was measured), not when it was written.
  bool write(const T& sample, dds_time_t at) const { return dds_write_ts(writer_.get(), &sample, at) == DDS_RETCODE_OK; }
  //! Unregisters the (key-less) instance: readers see it without writers, in-band after the last
  //! sample, at once (deleting the writer instead lingers until its data is acknowledged).
  bool unregister(const T& sample) const { return dds_unregister_instance(writer_.get(), &sample) == DDS_RETCODE_OK; }
  //! Number of readers currently matched.
  int matched() const {
    dds_publication_matched_status_t s{};
    if (dds_get_publication_matched_status(writer_.get(), &s) != DDS_RETCODE_OK) return 0;
    return static_cast<int>(s.current_count);
  }
  //! Waits (on DDS's matched status, not by polling) until at least n readers match.
  bool wait_matched(int n, double timeout_s) const { return detail::wait_matched(writer_.get(), true, n, timeout_s); }
  dds_entity_t get() const { return writer_.get(); }

 private:
  Entity topic_, writer_;
};

template <class T>
class Reader {
 public:
  static constexpr int kBatch = 16;  //!< samples taken per dds_take call

  Reader() = default;
  Reader(const Participant& p, const std::string& topic, const TopicQos& q) : samples_(std::make_unique<Buffers>()) {
    topic_ = Entity(detail::create_topic(p, TypeSupport<T>::descriptor(), topic));
    Qos qos;
    detail::apply(q, qos.get());
    reader_ = Entity(check(dds_create_reader(p.subscriber(), topic_.get(), qos.get(), nullptr),
                           "dds_create_reader(" + topic + ")"));
    condition_ = Entity(check(dds_create_readcondition(reader_.get(), DDS_ANY_STATE), "dds_create_readcondition(" + topic + ")"));
    for (int i = 0; i < kBatch; ++i) samples_->ptrs[i] = &samples_->data[i];
  }
  //! Takes every available sample, calling f(const T&, const dds_sample_info_t&) for each valid
  //! one, oldest first. Returns the number of valid samples. No allocation.
  template <class F>
  int take(F&& f) {
    return take(std::forward<F>(f), [](const dds_sample_info_t&) {});
  }
  //! As take(f), and calls g(const dds_sample_info_t&) for each sample without data (an instance
  //! disposed or left without writers, in order with the data: a writer's end is seen in-band).
  template <class F, class G>
  int take(F&& f, G&& g) {
    int n = 0;
    for (;;) {
      const dds_return_t got = dds_take(reader_.get(), samples_->ptrs.data(), samples_->info.data(), kBatch, kBatch);
      if (got <= 0) break;
      for (int i = 0; i < got; ++i) {
        if (!samples_->info[i].valid_data) {
          g(samples_->info[i]);
          continue;
        }
        f(samples_->data[i], samples_->info[i]);
        ++n;
      }
      if (got < kBatch) break;
    }
    return n;
  }
  //! Number of writers currently matched (alive).
  int matched() const {
    dds_subscription_matched_status_t s{};
    if (dds_get_subscription_matched_status(reader_.get(), &s) != DDS_RETCODE_OK) return 0;
    return static_cast<int>(s.current_count);
  }
  //! Waits (on DDS's matched status, not by polling) until at least n writers match.
  bool wait_matched(int n, double timeout_s) const { return detail::wait_matched(reader_.get(), false, n, timeout_s); }
  //! A read condition triggered while samples are available (attach it to a WaitSet).
  dds_entity_t condition() const { return condition_.get(); }
  dds_entity_t get() const { return reader_.get(); }

 private:
  struct Buffers {
    std::array<T, kBatch> data{};
    std::array<void*, kBatch> ptrs{};
    std::array<dds_sample_info_t, kBatch> info{};
  };
  std::unique_ptr<Buffers> samples_;
  Entity topic_, reader_, condition_;
};

//! A guard condition another thread (or a signal-handling thread) triggers to wake a wait.
class GuardCondition {
 public:
  GuardCondition() = default;
  explicit GuardCondition(const Participant& p)
      : guard_(check(dds_create_guardcondition(p.get()), "dds_create_guardcondition")) {}
  void trigger() const { dds_set_guardcondition(guard_.get(), true); }
  void clear() const { dds_set_guardcondition(guard_.get(), false); }
  bool triggered() const {
    bool t = false;
    dds_read_guardcondition(guard_.get(), &t);
    return t;
  }
  dds_entity_t get() const { return guard_.get(); }

 private:
  Entity guard_;
};

//! Waits on conditions (read conditions, guard conditions) with a timeout.
class WaitSet {
 public:
  WaitSet() = default;
  explicit WaitSet(const Participant& p) : waitset_(check(dds_create_waitset(p.get()), "dds_create_waitset")) {}
  void attach(dds_entity_t condition) {
    check(dds_waitset_attach(waitset_.get(), condition, static_cast<dds_attach_t>(condition)), "dds_waitset_attach");
  }
  //! Blocks until a condition triggers or `timeout_ns` passes. Returns the number of triggered
  //! conditions (0 on timeout, negative on error).
  int wait(dds_duration_t timeout_ns) const {
    return static_cast<int>(dds_waitset_wait(waitset_.get(), nullptr, 0, timeout_ns));
  }
  //! As wait(), but until the absolute time `deadline` (dds_time() clock) [ns].
  int wait_until(dds_time_t deadline) const {
    return static_cast<int>(dds_waitset_wait_until(waitset_.get(), nullptr, 0, deadline));
  }

 private:
  Entity waitset_;
};

}  // namespace fmpc::net
