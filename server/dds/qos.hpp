// Participant and endpoint QoS shared by the bridge (writers) and `amsim dds-echo` (readers).
// Reliability, durability and history are always set explicitly: Fast DDS defaults differ
// between writers (transient-local) and readers (best-effort), which silently breaks
// delivery. An XML profile may override each of them by profile name (topics.hpp).
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <cstdint>
#include <string>

namespace amsim::dds {

// Per-instance history depth of the sample topics: 0.2 s of a 10 kHz session that a reader
// may fall behind before the oldest unacknowledged samples are overwritten.
inline constexpr int kSampleHistoryDepth = 2000;
// Samples a sample writer's history (and its per-reader bookkeeping) is sized for up front:
// Fast DDS 2.9 grows the per-reader list one element at a time past its initial size,
// copying it each time, which with many sessions costs more than the writes themselves.
inline constexpr int kPreallocatedSamples = 20000;
// Last events per session kept for late joiners on amsim/session.
inline constexpr int kSessionHistoryDepth = 8;
// A session's vehicle (amsim/v2/vehicle) is written once: its one sample is what late
// joiners get.
inline constexpr int kVehicleHistoryDepth = 1;
// Control requests and commands per session: only the newest matters (lockstep answers
// one request at a time; latest mode wants the newest).
inline constexpr int kControlHistoryDepth = 1;
// The ROS 2 mirrors of the control topics are unkeyed (one instance for every session), so
// their history is shared: deep enough that sessions do not overwrite each other's request.
inline constexpr int kRos2ControlHistoryDepth = 256;
// Sessions (DDS instances) a writer or reader keeps history for at once: the live ones, since
// DdsBridge::endSession disposes and unregisters a session's instances when it ends.
inline constexpr int kMaxSessionInstances = 4096;
// Below this much free /dev/shm the shared-memory transport is left out (it would SIGBUS).
inline constexpr std::uint64_t kMinFreeShmBytes = 64ull << 20;

// Loads `profile_file` (or, when empty, FASTRTPS_DEFAULT_PROFILES_FILE / the default file)
// and returns the participant QoS: the file's default participant profile if it has one,
// Fast DDS defaults otherwise, with the shared-memory transport dropped when /dev/shm has
// less than kMinFreeShmBytes free. Throws an amsim::Error (invalid_dds_profile, path "dds_profile") if the file cannot be loaded.
// `note` receives a one-line explanation when the fallback was taken.
eprosima::fastdds::dds::DomainParticipantQos participantQos(const std::string& profile_file,
                                                            const std::string& name,
                                                            std::string& note);

// True when `dir` (normally /dev/shm) has at least `min_free` bytes available.
bool hasFreeSpace(const char* dir, std::uint64_t min_free);

// Built-in endpoint QoS (used when no XML profile of that name was loaded).
eprosima::fastdds::dds::DataWriterQos sampleWriterQos();
eprosima::fastdds::dds::DataWriterQos sessionWriterQos();
// Reliable, transient-local, keep-last kVehicleHistoryDepth per session.
eprosima::fastdds::dds::DataWriterQos vehicleWriterQos();
eprosima::fastdds::dds::DataReaderQos sampleReaderQos();
eprosima::fastdds::dds::DataReaderQos sessionReaderQos();
// External control, `depth` per instance (kControlHistoryDepth; the unkeyed ROS 2 mirrors
// kRos2ControlHistoryDepth). Requests are transient-local, so a controller that joins late
// gets the pending one; commands are volatile. All reliable, keep-last, written in the
// caller's thread (synchronous), since lockstep latency is the point.
eprosima::fastdds::dds::DataWriterQos controlRequestWriterQos(int depth);
eprosima::fastdds::dds::DataReaderQos controlRequestReaderQos(int depth);
eprosima::fastdds::dds::DataWriterQos controlCommandWriterQos(int depth);
eprosima::fastdds::dds::DataReaderQos controlCommandReaderQos(int depth);

}  // namespace amsim::dds
