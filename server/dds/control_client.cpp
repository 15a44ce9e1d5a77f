#include "server/dds/control_client.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"

#include "amsim_idl/amsimPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// How often the main thread looks at amsim/session (only the exit waits on it; requests
// are answered by the listener as they arrive).
constexpr std::chrono::milliseconds kSessionPollPeriod{10};

// Answers the session's requests as they arrive (in the Fast DDS receive thread, so one
// round trip costs no thread hop on this side).
class RequestAnswerer final : public fdds::DataReaderListener {
 public:
  RequestAnswerer(std::string session_id, const std::function<Vec8(const ControlRequestView&)>& law)
      : session_id_(std::move(session_id)), law_(law) {
    command_.session_id(session_id_);
  }
  void setWriter(fdds::DataWriter* writer) { writer_ = writer; }
  // Waits for a running answer to finish; none is given afterwards.
  void stop() {
    std::lock_guard lock(mutex_);
    stopped_ = true;
  }

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard lock(mutex_);
    if (stopped_) return;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&request_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || request_.session_id() != session_id_) continue;
      // Each instant once, in order: a request written again for a late joiner, or one
      // that an earlier answer already covered, is not answered again.
      if (answered_any_ && request_.seq() <= last_seq_) continue;
      ControlRequestView view;
      view.seq = request_.seq();
      view.t = request_.t();
      view.Ts = request_.Ts();
      view.input = controlInputOf(request_);
      const Vec8 u = law_(view);
      command_.seq(request_.seq());
      for (int i = 0; i < kDof; ++i) command_.u()[static_cast<std::size_t>(i)] = u[i];
      if (!writer_->write(&command_))
        std::fprintf(stderr, "amsim controller: writing the command for seq %llu failed\n",
                     static_cast<unsigned long long>(request_.seq()));
      answered_any_ = true;
      last_seq_ = request_.seq();
    }
  }

 private:
  const std::string session_id_;
  const std::function<Vec8(const ControlRequestView&)>& law_;
  fdds::DataWriter* writer_ = nullptr;
  std::mutex mutex_;  // Fast DDS may call from more than one receive thread
  amsim::ControlRequest request_;
  amsim::ControlCommand command_;
  bool answered_any_ = false;
  bool stopped_ = false;
  std::uint64_t last_seq_ = 0;
};

fdds::Topic* makeTopic(fdds::DomainParticipant* participant, fdds::TypeSupport type, const char* name) {
  if (type.register_type(participant) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(std::string("cannot register the DDS type ") + type.get_type_name());
  fdds::Topic* topic = participant->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw std::runtime_error(std::string("cannot create the DDS topic ") + name);
  return topic;
}

// After this long without an event of the session, say so once (wrong id or domain?).
constexpr std::chrono::seconds kUnseenWarning{10};

// The session's final state once it has ended, or "" while it runs; `seen` is set when an
// event of the session was read.
std::string takeEnd(fdds::DataReader* reader, const std::string& session_id, bool& seen) {
  amsim::SessionEvent event;
  fdds::SampleInfo info;
  std::string end;
  while (reader->take_next_sample(&event, &info) == ReturnCode_t::RETCODE_OK) {
    if (event.session_id() != session_id && info.valid_data) continue;
    if (info.valid_data) {
      seen = true;
      if (event.state() != "running" && event.state() != "paused") end = event.state();
    } else if (info.instance_state != fdds::ALIVE_INSTANCE_STATE && end.empty()) {
      // The key of an invalid sample is not filled in: look it up from its instance.
      amsim::SessionEvent key;
      if (reader->get_key_value(&key, info.instance_handle) == ReturnCode_t::RETCODE_OK &&
          key.session_id() == session_id)
        end = "deleted";
    }
  }
  return end;
}

}  // namespace

std::string runControlClient(const ControlClientOptions& options,
                             const std::function<Vec8(const ControlRequestView&)>& law) {
  std::string note;
  const auto participant_qos = participantQos(options.profile_file, "amsim controller", note);
  if (!note.empty()) std::fprintf(stderr, "amsim controller: %s\n", note.c_str());
  RequestAnswerer answerer(options.session_id, law);
  // Declared after the answerer: the participant (and its listener calls) goes first.
  Participant participant =
      Participant::create(static_cast<fdds::DomainId_t>(options.domain), participant_qos);
  if (!participant)
    throw std::runtime_error("cannot create a DDS participant on domain " + std::to_string(options.domain));

  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher == nullptr || subscriber == nullptr)
    throw std::runtime_error("cannot create the DDS publisher or subscriber");

  fdds::DataWriterQos command_qos = controlCommandWriterQos(kControlHistoryDepth);
  publisher->get_datawriter_qos_from_profile(kControlCommandWriterProfile, command_qos);
  fdds::DataWriter* command_writer = publisher->create_datawriter(
      makeTopic(participant.get(), fdds::TypeSupport(new amsim::ControlCommandPubSubType()), kControlCommandTopic),
      command_qos);
  if (command_writer == nullptr) throw std::runtime_error(std::string("cannot write ") + kControlCommandTopic);
  answerer.setWriter(command_writer);

  fdds::DataReaderQos session_qos = sessionReaderQos();
  subscriber->get_datareader_qos_from_profile(kSessionReaderProfile, session_qos);
  fdds::DataReader* session_reader = subscriber->create_datareader(
      makeTopic(participant.get(), fdds::TypeSupport(new amsim::SessionEventPubSubType()), kSessionTopic),
      session_qos);
  if (session_reader == nullptr) throw std::runtime_error(std::string("cannot read ") + kSessionTopic);

  // Last, once the command writer exists: the first request may arrive at once.
  fdds::DataReaderQos request_qos = controlRequestReaderQos(kControlHistoryDepth);
  subscriber->get_datareader_qos_from_profile(kControlRequestReaderProfile, request_qos);
  fdds::DataReader* request_reader = subscriber->create_datareader(
      makeTopic(participant.get(), fdds::TypeSupport(new amsim::ControlRequestPubSubType()), kControlRequestTopic),
      request_qos, &answerer);
  if (request_reader == nullptr) throw std::runtime_error(std::string("cannot read ") + kControlRequestTopic);
  std::fprintf(stderr, "amsim controller: on DDS domain %d for session %s\n", options.domain,
               options.session_id.c_str());

  std::string end;
  bool seen = false, warned = false;
  const auto started = std::chrono::steady_clock::now();
  while ((end = takeEnd(session_reader, options.session_id, seen)).empty()) {
    if (!seen && !warned && std::chrono::steady_clock::now() - started > kUnseenWarning) {
      std::fprintf(stderr,
                   "amsim controller: no event of session %s on %s yet: is it on DDS domain %d, "
                   "with the same profile? (still waiting)\n",
                   options.session_id.c_str(), kSessionTopic, options.domain);
      warned = true;
    }
    std::this_thread::sleep_for(kSessionPollPeriod);
  }
  // No more answers once the session is over; then every entity goes with the participant.
  request_reader->set_listener(nullptr);
  answerer.stop();
  participant.close();
  return end;
}

}  // namespace amsim::dds
