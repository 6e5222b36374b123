#include "tsdslam/dds/dds.hpp"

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
  participant_ = Entity(Check(dds_create_participant(options.domain_id, nullptr, nullptr),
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

}  // namespace tsdslam::dds
