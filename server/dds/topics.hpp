// DDS topic names of amsim's public contract (idl/amsim.idl, docs/dds.md). The ROS 2 mirror
// topics carry the "rt/" prefix ROS 2 puts on every topic it maps to DDS.
#pragma once

namespace amsim::dds {

inline constexpr const char* kStateTopic = "amsim/state";
inline constexpr const char* kTorqueTopic = "amsim/torque";
inline constexpr const char* kSessionTopic = "amsim/session";
// External control (docs/external-control.md): the server writes requests, reads commands.
inline constexpr const char* kControlRequestTopic = "amsim/control_request";
inline constexpr const char* kControlCommandTopic = "amsim/control_command";

inline constexpr const char* kRos2StateTopic = "rt/amsim/state";
inline constexpr const char* kRos2TorqueTopic = "rt/amsim/torque";
inline constexpr const char* kRos2SessionTopic = "rt/amsim/session";
inline constexpr const char* kRos2ControlRequestTopic = "rt/amsim/control_request";
inline constexpr const char* kRos2ControlCommandTopic = "rt/amsim/control_command";

// Names of the optional XML data_writer / data_reader profiles that override the built-in
// QoS of each topic (docs/dds.md, server/dds/profiles/loopback.xml).
inline constexpr const char* kStateWriterProfile = "amsim_state_writer";
inline constexpr const char* kTorqueWriterProfile = "amsim_torque_writer";
inline constexpr const char* kSessionWriterProfile = "amsim_session_writer";
inline constexpr const char* kSampleReaderProfile = "amsim_sample_reader";
inline constexpr const char* kSessionReaderProfile = "amsim_session_reader";
inline constexpr const char* kControlRequestWriterProfile = "amsim_control_request_writer";
inline constexpr const char* kControlRequestReaderProfile = "amsim_control_request_reader";
inline constexpr const char* kControlCommandWriterProfile = "amsim_control_command_writer";
inline constexpr const char* kControlCommandReaderProfile = "amsim_control_command_reader";

}  // namespace amsim::dds
