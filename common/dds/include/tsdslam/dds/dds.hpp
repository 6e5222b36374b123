#pragma once
// Small RAII types over the Cyclone DDS C API (dds/dds.h): every entity is deleted when its owner
// goes out of scope, every failing call throws DdsError with the call and Cyclone's reason.
//
// Thread safety: Cyclone's C API is thread-safe; these wrappers add no state beyond the handle,
// so one Writer may be used from several threads, and one Reader from one thread at a time.

#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <dds/dds.h>

namespace tsdslam::dds {

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Returns rc when it is a valid entity or a success code; throws DdsError naming `what` else.
dds_entity_t Check(dds_entity_t rc, const char* what);

/// Owns one DDS entity handle (participant, topic, reader, writer, waitset, ...).
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity() { reset(); }
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void reset();

 private:
  dds_entity_t handle_ = 0;
};

/// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos& other) : qos_(dds_create_qos()) { dds_copy_qos(qos_, other.qos_); }
  Qos& operator=(const Qos& other) {
    if (this != &other) dds_copy_qos(qos_, other.qos_);
    return *this;
  }
  dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// Where a participant gets its Cyclone configuration: a config XML text (or file:// URI) of its
/// own, or (empty) the CYCLONEDDS_URI environment variable.
struct ParticipantOptions {
  uint32_t domain_id = 0;
  std::string config;
};

/// A domain participant. With options.config set, the domain is created with that configuration
/// (so a process needs no environment); a domain already created in this process is reused.
/// With TSDSLAM_DDS_HIDE_PROCESS=1 in the environment it announces no process name, pid or host
/// name (Cyclone's discovery data carries them otherwise, in the clear even with DDS Security).
class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  dds_entity_t get() const { return participant_.get(); }

 private:
  Entity domain_;
  Entity participant_;
};

/// Maps a generated C type to its descriptor and topic name (specialized in wire_types.hpp).
template <typename T>
struct WireTraits;

template <typename T>
class Topic {
 public:
  explicit Topic(const Participant& participant)
      : topic_(Check(dds_create_topic(participant.get(), WireTraits<T>::descriptor(),
                                      WireTraits<T>::kTopicName, nullptr, nullptr),
                     WireTraits<T>::kTopicName)) {}
  /// The type under a name of the caller's (e.g. one topic per robot: "rt/r1/scan").
  Topic(const Participant& participant, const std::string& name)
      : topic_(Check(dds_create_topic(participant.get(), WireTraits<T>::descriptor(), name.c_str(),
                                      nullptr, nullptr),
                     name.c_str())) {}
  dds_entity_t get() const { return topic_.get(); }

 private:
  Entity topic_;
};

/// A publisher or subscriber restricted to one DDS partition (empty: the default partition).
Entity CreatePublisher(const Participant& participant, const std::string& partition);
Entity CreateSubscriber(const Participant& participant, const std::string& partition);

template <typename T>
class Writer {
 public:
  /// parent: a participant, or a publisher made by CreatePublisher.
  Writer(dds_entity_t parent, const Topic<T>& topic, const Qos& qos)
      : writer_(Check(dds_create_writer(parent, topic.get(), qos.get(), nullptr), "create writer")) {}
  /// Writes one sample; false (not an exception) when Cyclone refuses it, e.g. on timeout.
  bool write(const T& sample) const { return dds_write(writer_.get(), &sample) >= 0; }
  /// Number of matched readers (0 until discovery completes).
  int matchedReaders() const;
  dds_entity_t get() const { return writer_.get(); }

 private:
  Entity writer_;
};

template <typename T>
class Reader {
 public:
  /// parent: a participant, or a subscriber made by CreateSubscriber.
  Reader(dds_entity_t parent, const Topic<T>& topic, const Qos& qos)
      : reader_(Check(dds_create_reader(parent, topic.get(), qos.get(), nullptr), "create reader")),
        condition_(Check(dds_create_readcondition(reader_.get(), DDS_ANY_STATE), "readcondition")) {}

  /// Takes every available sample and calls visit(sample, info) for those with valid data.
  /// Returns the number of valid samples.
  template <typename F>
  int takeEach(F&& visit) {
    constexpr int kBatch = 32;
    int valid = 0;
    for (;;) {
      void* samples[kBatch] = {nullptr};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader_.get(), samples, infos, kBatch, kBatch);
      if (n <= 0) return valid;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        ++valid;
        visit(*static_cast<const T*>(samples[i]), infos[i]);
      }
      dds_return_loan(reader_.get(), samples, n);
      if (n < kBatch) return valid;
    }
  }
  int matchedWriters() const;
  dds_entity_t get() const { return reader_.get(); }
  /// Triggers while samples are available (attach to a WaitSet).
  dds_entity_t condition() const { return condition_.get(); }

 private:
  Entity reader_;
  Entity condition_;
};

/// A condition another thread can raise to wake a WaitSet (e.g. for shutdown).
class GuardCondition {
 public:
  explicit GuardCondition(const Participant& participant)
      : guard_(Check(dds_create_guardcondition(participant.get()), "guard condition")) {}
  void raise() const { dds_set_guardcondition(guard_.get(), true); }
  void clear() const {
    bool was = false;
    dds_take_guardcondition(guard_.get(), &was);
  }
  dds_entity_t get() const { return guard_.get(); }

 private:
  Entity guard_;
};

class WaitSet {
 public:
  explicit WaitSet(const Participant& participant)
      : waitset_(Check(dds_create_waitset(participant.get()), "waitset")) {}
  void attach(dds_entity_t condition) const {
    Check(dds_waitset_attach(waitset_.get(), condition, condition), "waitset attach");
  }
  /// Blocks until a condition triggers or timeout_ns passes; returns the triggered count.
  int wait(int64_t timeout_ns) const {
    return dds_waitset_wait(waitset_.get(), nullptr, 0, timeout_ns);
  }

 private:
  Entity waitset_;
};

template <typename T>
int Writer<T>::matchedReaders() const {
  dds_publication_matched_status_t status{};
  if (dds_get_publication_matched_status(writer_.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

template <typename T>
int Reader<T>::matchedWriters() const {
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(reader_.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

/// The single DDS partition of the writer that sent a sample (from its publication handle, as
/// the reader matched it), or empty when it has none, several, or is no longer matched. The
/// partition is what DDS Security grants per identity, so it authenticates who wrote a sample.
std::string WriterPartition(dds_entity_t reader, dds_instance_handle_t publication_handle);

/// A writer a reader has matched, from a sample's publication handle.
struct MatchedWriter {
  /// As WriterPartition.
  std::string partition;
  /// A 64-bit hash of the writer's GUID; 0 when it is no longer matched. The GUID outlives the
  /// match: a writer whose participant's lease expired (a link cut for longer than the lease) and
  /// that is discovered again keeps it, while its publication handle is a new one. A new writer
  /// (a restarted client) has a new GUID. With DDS Security the GUID's prefix is bound to the
  /// authenticated identity, so it cannot be borrowed by another participant.
  uint64_t identity = 0;
};
MatchedWriter DescribeWriter(dds_entity_t reader, dds_instance_handle_t publication_handle);

/// Copies a C string into a bounded IDL string member (char[N]), truncating; always terminated.
template <size_t N>
void CopyBounded(char (&dst)[N], const std::string& src) {
  const size_t n = src.size() < N - 1 ? src.size() : N - 1;
  src.copy(dst, n);
  dst[n] = '\0';
}

/// The bounded string member as std::string, or empty when it is not terminated within N.
template <size_t N>
std::string FromBounded(const char (&src)[N]) {
  for (size_t i = 0; i < N; ++i) {
    if (src[i] == '\0') return std::string(src, i);
  }
  return {};
}

}  // namespace tsdslam::dds
