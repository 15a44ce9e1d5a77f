// DDS topic names of amsim's public contract (idl/amsim.idl, idl/amsim_v2.idl, docs/dds.md).
// The ROS 2 mirror topics carry the "rt/" prefix ROS 2 puts on every topic it maps to DDS.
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

// Version 2 (idl/amsim_v2.idl): the n-coordinate types, under their own names so that a
// version 1 reader never meets a type it cannot read. amsim/session has no v2: its type
// carries no coordinates.
inline constexpr const char* kV2StateTopic = "amsim/v2/state";
inline constexpr const char* kV2TorqueTopic = "amsim/v2/torque";
inline constexpr const char* kV2VehicleTopic = "amsim/v2/vehicle";
inline constexpr const char* kV2ControlRequestTopic = "amsim/v2/control_request";
inline constexpr const char* kV2ControlCommandTopic = "amsim/v2/control_command";

inline constexpr const char* kRos2V2StateTopic = "rt/amsim/v2/state";
inline constexpr const char* kRos2V2TorqueTopic = "rt/amsim/v2/torque";
inline constexpr const char* kRos2V2VehicleTopic = "rt/amsim/v2/vehicle";
inline constexpr const char* kRos2V2ControlRequestTopic = "rt/amsim/v2/control_request";
inline constexpr const char* kRos2V2ControlCommandTopic = "rt/amsim/v2/control_command";

// Names of the optional XML data_writer / data_reader profiles that override the built-in
// QoS of each topic (docs/dds.md, server/dds/profiles/loopback.xml). A role's profile applies
// to both versions of its topic (amsim_state_writer to amsim/state and amsim/v2/state).
inline constexpr const char* kStateWriterProfile = "amsim_state_writer";
inline constexpr const char* kTorqueWriterProfile = "amsim_torque_writer";
inline constexpr const char* kSessionWriterProfile = "amsim_session_writer";
inline constexpr const char* kVehicleWriterProfile = "amsim_vehicle_writer";
inline constexpr const char* kSampleReaderProfile = "amsim_sample_reader";
inline constexpr const char* kSessionReaderProfile = "amsim_session_reader";
inline constexpr const char* kControlRequestWriterProfile = "amsim_control_request_writer";
inline constexpr const char* kControlRequestReaderProfile = "amsim_control_request_reader";
inline constexpr const char* kControlCommandWriterProfile = "amsim_control_command_writer";
inline constexpr const char* kControlCommandReaderProfile = "amsim_control_command_reader";

}  // namespace amsim::dds
