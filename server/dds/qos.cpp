#include "server/dds/qos.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <sys/statvfs.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <stdexcept>

#include "sim/core/error.hpp"

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using eprosima::fastrtps::Duration_t;

namespace {

// The free-space threshold, overridable (AMSIM_DDS_SHM_MIN_FREE, bytes) so that operators
// and tests can force the UDP-only path on a machine with a large /dev/shm.
std::uint64_t minFreeShmBytes() {
  if (const char* value = std::getenv("AMSIM_DDS_SHM_MIN_FREE")) {
    char* end = nullptr;
    const unsigned long long parsed = std::strtoull(value, &end, 10);
    if (end != value && *end == '\0') return parsed;
  }
  return kMinFreeShmBytes;
}

bool isSharedMemory(const std::shared_ptr<eprosima::fastdds::rtps::TransportDescriptorInterface>& d) {
  return dynamic_cast<const eprosima::fastdds::rtps::SharedMemTransportDescriptor*>(d.get()) != nullptr;
}

// Fast DDS 2.9 sizes a keyed KEEP_LAST history as depth * max_instances, so max_instances
// must be a positive bound (LENGTH_UNLIMITED makes every write time out). The pool grows on
// demand from allocated_samples; this is a ceiling, not an allocation.
void perSessionLimits(fdds::ResourceLimitsQosPolicy& limits, int depth) {
  limits.max_instances = kMaxSessionInstances;
  limits.max_samples = fdds::LENGTH_UNLIMITED;
  limits.max_samples_per_instance = depth;
}

}  // namespace

bool hasFreeSpace(const char* dir, std::uint64_t min_free) {
  struct statvfs info {};
  if (statvfs(dir, &info) != 0) return false;
  return static_cast<std::uint64_t>(info.f_bavail) * info.f_frsize >= min_free;
}

fdds::DomainParticipantQos participantQos(const std::string& profile_file, const std::string& name,
                                          std::string& note) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (!profile_file.empty()) {
    // Fast DDS 2.9 takes its default participant QoS from the default profile only on the
    // first load_profiles(), which reads FASTRTPS_DEFAULT_PROFILES_FILE; a file loaded with
    // load_XML_profiles_file alone would leave the participant on built-in defaults.
    ::setenv("FASTRTPS_DEFAULT_PROFILES_FILE", profile_file.c_str(), 1);
  }
  factory->load_profiles();
  if (!profile_file.empty() &&
      factory->load_XML_profiles_file(profile_file) != ReturnCode_t::RETCODE_OK) {
    throw Error(ErrorKind::kInvalidInput, "invalid_dds_profile",
                "DDS profile '" + profile_file + "' could not be loaded (missing file or invalid Fast DDS XML)",
                "dds_profile");
  }
  // A copy of PARTICIPANT_QOS_DEFAULT would ignore the XML; the factory's default does not.
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  qos.name(name);

  const std::uint64_t min_free = minFreeShmBytes();
  if (!hasFreeSpace("/dev/shm", min_free)) {
    auto& transport = qos.transport();
    const bool had_shm = transport.use_builtin_transports ||
                         std::any_of(transport.user_transports.begin(),
                                     transport.user_transports.end(), isSharedMemory);
    if (had_shm) {
      transport.use_builtin_transports = false;
      std::erase_if(transport.user_transports, isSharedMemory);
      if (transport.user_transports.empty()) {
        transport.user_transports.push_back(
            std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
      }
      note = "DDS: /dev/shm has less than " + std::to_string(min_free >> 20) +
             " MB free; using UDP only (no shared-memory transport)";
    }
  }
  return qos;
}

namespace {
// Reliable, keep-last, bounded per session: what every amsim writer has in common.
fdds::DataWriterQos reliableKeepLastWriterQos(fdds::DurabilityQosPolicyKind durability, int depth,
                                              std::uint32_t heartbeat_ns) {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  // The writer thread, not the simulation, would wait here; keep it short anyway.
  qos.reliability().max_blocking_time = Duration_t(0, 50'000'000);
  qos.durability().kind = durability;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = depth;
  perSessionLimits(qos.resource_limits(), depth);
  qos.reliable_writer_qos().times.heartbeatPeriod = Duration_t(0, heartbeat_ns);
  return qos;
}
}  // namespace

fdds::DataWriterQos sampleWriterQos() {
  // Frequent heartbeats let a reader that missed a packet recover within a few ms worth of
  // samples instead of the 3 s default.
  fdds::DataWriterQos qos =
      reliableKeepLastWriterQos(fdds::VOLATILE_DURABILITY_QOS, kSampleHistoryDepth, 50'000'000);
  qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  qos.resource_limits().allocated_samples = kPreallocatedSamples;
  return qos;
}

fdds::DataWriterQos sessionWriterQos() {
  return reliableKeepLastWriterQos(fdds::TRANSIENT_LOCAL_DURABILITY_QOS, kSessionHistoryDepth,
                                   100'000'000);
}

fdds::DataWriterQos vehicleWriterQos() {
  return reliableKeepLastWriterQos(fdds::TRANSIENT_LOCAL_DURABILITY_QOS, kVehicleHistoryDepth, 100'000'000);
}

fdds::DataReaderQos sampleReaderQos() {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = kSampleHistoryDepth;
  perSessionLimits(qos.resource_limits(), kSampleHistoryDepth);
  return qos;
}

fdds::DataReaderQos sessionReaderQos() {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = kSessionHistoryDepth;
  perSessionLimits(qos.resource_limits(), kSessionHistoryDepth);
  return qos;
}

namespace {
fdds::DataReaderQos reliableKeepLastReaderQos(fdds::DurabilityQosPolicyKind durability, int depth) {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = durability;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = depth;
  perSessionLimits(qos.resource_limits(), depth);
  return qos;
}

fdds::DataWriterQos controlWriterQos(fdds::DurabilityQosPolicyKind durability, int depth) {
  // Heartbeats only matter when a packet was lost; 20 ms bounds that stall.
  fdds::DataWriterQos qos = reliableKeepLastWriterQos(durability, depth, 20'000'000);
  // Written by the thread that has the value (a simulation worker, a controller's
  // listener): no hop through Fast DDS's asynchronous thread.
  qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  return qos;
}
}  // namespace

fdds::DataWriterQos controlRequestWriterQos(int depth) {
  return controlWriterQos(fdds::TRANSIENT_LOCAL_DURABILITY_QOS, depth);
}

fdds::DataReaderQos controlRequestReaderQos(int depth) {
  return reliableKeepLastReaderQos(fdds::TRANSIENT_LOCAL_DURABILITY_QOS, depth);
}

fdds::DataWriterQos controlCommandWriterQos(int depth) {
  return controlWriterQos(fdds::VOLATILE_DURABILITY_QOS, depth);
}

fdds::DataReaderQos controlCommandReaderQos(int depth) {
  return reliableKeepLastReaderQos(fdds::VOLATILE_DURABILITY_QOS, depth);
}

}  // namespace amsim::dds
