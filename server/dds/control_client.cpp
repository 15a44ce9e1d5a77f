#include "server/dds/control_client.hpp"
#include "server/dds/dds_error.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/endpoints.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"
#include "sim/core/error.hpp"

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

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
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

// Answers the sessions' requests as they arrive (in the Fast DDS receive thread, so one
// round trip costs no thread hop on this side).
class RequestAnswerer final : public fdds::DataReaderListener {
 public:
  RequestAnswerer(const std::vector<std::string>& session_ids, const SessionLaw& law) : law_(law) {
    for (std::size_t i = 0; i < session_ids.size(); ++i) sessions_.emplace(session_ids[i], Answered{i});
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
      if (!info.valid_data) continue;
      const auto it = sessions_.find(request_.session_id());
      if (it == sessions_.end()) continue;  // another controller's session
      Answered& session = it->second;
      // Each instant once, in order: a request written again for a late joiner, or one
      // that an earlier answer already covered, is not answered again.
      if (session.any && request_.seq() <= session.last_seq) continue;
      ControlRequestView view;
      view.seq = request_.seq();
      view.t = request_.t();
      view.Ts = request_.Ts();
      view.input = controlInputOf(request_);
      const VecN u = law_(session.index, view);
      command_.session_id(request_.session_id());
      command_.seq(request_.seq());
      for (int i = 0; i < kDof; ++i) command_.u()[static_cast<std::size_t>(i)] = u[i];
      if (!writer_->write(&command_))
        std::fprintf(stderr, "amsim controller: writing the command for seq %llu of session %s failed\n",
                     static_cast<unsigned long long>(request_.seq()), request_.session_id().c_str());
      session.any = true;
      session.last_seq = request_.seq();
    }
  }

 private:
  struct Answered {
    std::size_t index = 0;  // in session_ids
    bool any = false;
    std::uint64_t last_seq = 0;
  };
  const SessionLaw& law_;
  std::map<std::string, Answered> sessions_;  // fixed after construction
  fdds::DataWriter* writer_ = nullptr;
  std::mutex mutex_;  // Fast DDS may call from more than one receive thread
  amsim::ControlRequest request_;
  amsim::ControlCommand command_;
  bool stopped_ = false;
};

// After this long without an event of the session, say so once (wrong id or domain?).
constexpr std::chrono::seconds kUnseenWarning{10};

// Reads amsim/session: each watched session's final state once it has ended ("" while it
// runs) in `ends`, and `seen` set for a session once an event of it was read.
void takeEnds(fdds::DataReader* reader, const std::vector<std::string>& ids, std::vector<std::string>& ends,
              std::vector<bool>& seen) {
  amsim::SessionEvent event;
  fdds::SampleInfo info;
  const auto indexOf = [&](const std::string& id) {
    return static_cast<std::size_t>(std::find(ids.begin(), ids.end(), id) - ids.begin());
  };
  while (reader->take_next_sample(&event, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) {
      const std::size_t i = indexOf(event.session_id());
      if (i == ids.size()) continue;
      seen[i] = true;
      if (ends[i].empty() && event.state() != "running" && event.state() != "paused") ends[i] = event.state();
    } else if (info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
      // The key of an invalid sample is not filled in: look it up from its instance.
      amsim::SessionEvent key;
      if (reader->get_key_value(&key, info.instance_handle) != ReturnCode_t::RETCODE_OK) continue;
      const std::size_t i = indexOf(key.session_id());
      if (i != ids.size() && ends[i].empty()) ends[i] = "deleted";
    }
  }
}

// Blocks until `writer` has matched a reader (the server's), saying once after a while
// that it still waits (no server on this domain, or another profile).
void waitForCommandReader(fdds::DataWriter* writer, int domain) {
  const auto started = std::chrono::steady_clock::now();
  bool warned = false;
  fdds::PublicationMatchedStatus status;
  while (writer->get_publication_matched_status(status) == ReturnCode_t::RETCODE_OK && status.current_count == 0) {
    if (!warned && std::chrono::steady_clock::now() - started > kUnseenWarning) {
      std::fprintf(stderr,
                   "amsim controller: no server reads %s on DDS domain %d yet (same profile?); still waiting\n",
                   kControlCommandTopic, domain);
      warned = true;
    }
    std::this_thread::sleep_for(kSessionPollPeriod);
  }
}

}  // namespace

std::vector<std::string> runControlClient(const ControlClientOptions& options, const SessionLaw& law) {
  const std::vector<std::string>& ids = options.session_ids;
  if (ids.empty()) throw fieldError("session", "no session to control", "missing_field");
  std::string note;
  const auto participant_qos = participantQos(options.profile_file, "amsim controller", note);
  if (!note.empty()) std::fprintf(stderr, "amsim controller: %s\n", note.c_str());
  RequestAnswerer answerer(ids, law);
  // Declared after the answerer: the participant (and its listener calls) goes first.
  Participant participant =
      Participant::create(static_cast<fdds::DomainId_t>(options.domain), participant_qos);
  if (!participant)
    throw entityUnavailable("a participant on domain " + std::to_string(options.domain));

  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher == nullptr || subscriber == nullptr)
    throw entityUnavailable("the publisher or the subscriber");

  fdds::DataWriter* command_writer = publisher->create_datawriter(
      createTopic(participant.get(), fdds::TypeSupport(new amsim::ControlCommandPubSubType()), kControlCommandTopic),
      writerQos(publisher, kControlCommandWriterProfile, controlCommandWriterQos(kControlHistoryDepth)));
  if (command_writer == nullptr) throw entityUnavailable(std::string("the writer of ") + kControlCommandTopic);
  answerer.setWriter(command_writer);

  fdds::DataReader* session_reader = subscriber->create_datareader(
      createTopic(participant.get(), fdds::TypeSupport(new amsim::SessionEventPubSubType()), kSessionTopic),
      readerQos(subscriber, kSessionReaderProfile, sessionReaderQos()));
  if (session_reader == nullptr) throw entityUnavailable(std::string("the reader of ") + kSessionTopic);

  // A command written before the server's command reader has matched this writer is lost
  // (the reader is VOLATILE, and a request already answered is not answered again), and
  // discovery may match the request topic first: so the requests are read only once the
  // command writer reaches a server.
  waitForCommandReader(command_writer, options.domain);

  // Last, once the command writer is matched: the first request may arrive at once.
  fdds::DataReader* request_reader = subscriber->create_datareader(
      createTopic(participant.get(), fdds::TypeSupport(new amsim::ControlRequestPubSubType()), kControlRequestTopic),
      readerQos(subscriber, kControlRequestReaderProfile, controlRequestReaderQos(kControlHistoryDepth)), &answerer);
  if (request_reader == nullptr) throw entityUnavailable(std::string("the reader of ") + kControlRequestTopic);
  std::string names;
  for (const auto& id : ids) names += (names.empty() ? "" : ", ") + id;
  std::fprintf(stderr, "amsim controller: on DDS domain %d for session%s %s\n", options.domain,
               ids.size() > 1 ? "s" : "", names.c_str());

  std::vector<std::string> ends(ids.size());
  std::vector<bool> seen(ids.size(), false);
  bool warned = false;
  const auto started = std::chrono::steady_clock::now();
  for (;;) {
    takeEnds(session_reader, ids, ends, seen);
    if (std::all_of(ends.begin(), ends.end(), [](const std::string& e) { return !e.empty(); })) break;
    if (!warned && std::chrono::steady_clock::now() - started > kUnseenWarning) {
      for (std::size_t i = 0; i < ids.size(); ++i)
        if (!seen[i])
          std::fprintf(stderr,
                       "amsim controller: no event of session %s on %s yet: is it on DDS domain %d, "
                       "with the same profile? (still waiting)\n",
                       ids[i].c_str(), kSessionTopic, options.domain);
      warned = true;
    }
    std::this_thread::sleep_for(kSessionPollPeriod);
  }
  // No more answers once the sessions are over; then every entity goes with the participant.
  request_reader->set_listener(nullptr);
  answerer.stop();
  participant.close();
  return ends;
}

}  // namespace amsim::dds
