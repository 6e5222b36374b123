#include "tsdslam/dds/dds.hpp"

#include <cstdlib>

namespace tsdslam::dds {

dds_entity_t Check(dds_entity_t rc, const char* what) {
  if (rc < 0) {
    throw DdsError(std::string(what) + ": " + dds_strretcode(rc));
  }
  return rc;
}

void Entity::reset() {
  if (handle_ > 0) dds_delete(handle_);
  handle_ = 0;
}

Participant::Participant(const ParticipantOptions& options) {
  if (!options.config.empty()) {
    const dds_entity_t domain = dds_create_domain(options.domain_id, options.config.c_str());
    if (domain >= 0) {
      domain_ = Entity(domain);
    } else if (domain != DDS_RETCODE_PRECONDITION_NOT_MET) {  // NOT_MET: exists in this process
      Check(domain, "create domain (check the Cyclone DDS configuration)");
    }
  }
  // Cyclone announces the process name, pid and host name in its discovery data unless the
  // participant's QoS has them already; set there, they stay local (dds_qset_prop does not
  // propagate a property), so none goes on the wire.
  Qos qos;
  const char* hide = std::getenv("TSDSLAM_DDS_HIDE_PROCESS");
  if (hide != nullptr && *hide != '\0' && std::string(hide) != "0") {
    for (const char* name : {"__ProcessName", "__Pid", "__Hostname"}) dds_qset_prop(qos.get(), name, "");
  }
  participant_ = Entity(Check(dds_create_participant(options.domain_id, qos.get(), nullptr),
                              "create participant"));
}

namespace {
Entity CreateGroup(const Participant& participant, const std::string& partition, bool publisher) {
  Qos qos;
  if (!partition.empty()) dds_qset_partition1(qos.get(), partition.c_str());
  return Entity(Check(publisher ? dds_create_publisher(participant.get(), qos.get(), nullptr)
                                : dds_create_subscriber(participant.get(), qos.get(), nullptr),
                      publisher ? "create publisher" : "create subscriber"));
}
}  // namespace

Entity CreatePublisher(const Participant& participant, const std::string& partition) {
  return CreateGroup(participant, partition, true);
}
Entity CreateSubscriber(const Participant& participant, const std::string& partition) {
  return CreateGroup(participant, partition, false);
}

std::string WriterPartition(dds_entity_t reader, dds_instance_handle_t publication_handle) {
  return DescribeWriter(reader, publication_handle).partition;
}

MatchedWriter DescribeWriter(dds_entity_t reader, dds_instance_handle_t publication_handle) {
  dds_builtintopic_endpoint_t* endpoint = dds_get_matched_publication_data(reader, publication_handle);
  if (endpoint == nullptr) return {};
  MatchedWriter result;
  uint32_t n = 0;
  char** names = nullptr;
  if (endpoint->qos != nullptr && dds_qget_partition(endpoint->qos, &n, &names)) {
    if (n == 1 && names != nullptr && names[0] != nullptr) result.partition = names[0];
    for (uint32_t i = 0; i < n; ++i) dds_free(names[i]);
    dds_free(names);
  }
  // FNV-1a over the 16 bytes of the GUID (never 0 in practice; 0 is kept for "unmatched").
  uint64_t hash = 14695981039346656037ull;
  for (const uint8_t byte : endpoint->key.v) hash = (hash ^ byte) * 1099511628211ull;
  result.identity = hash == 0 ? 1 : hash;
  dds_builtintopic_free_endpoint(endpoint);
  return result;
}

}  // namespace tsdslam::dds
