#include "server/dds/control_client.hpp"
#include "server/dds/dds_error.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/endpoints.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"
#include "sim/core/error.hpp"

#include "amsim_idl/amsimPubSubTypes.h"
#include "amsim_idl/amsim_v2PubSubTypes.h"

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
#include <optional>
#include <stdexcept>
#include <thread>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// How often the main thread looks at amsim/session (only the exit waits on it; requests
// are answered by the listener as they arrive).
constexpr std::chrono::milliseconds kSessionPollPeriod{10};

// Which sessions this process answers, and which seq of each it answered last: shared by
// the request readers of both versions, so that each instant is answered once whichever
// version brought it first (a server with --dds-topics both writes an 8-coordinate
// session's request on v1 and v2).
class RequestAnswerer {
 public:
  RequestAnswerer(const std::vector<std::string>& session_ids, const SessionLaw& law) : law_(law) {
    for (std::size_t i = 0; i < session_ids.size(); ++i) sessions_.emplace(session_ids[i], Answered{i});
  }
  // Waits for a running answer to finish; none is given afterwards.
  void stop() {
    std::lock_guard lock(mutex_);
    stopped_ = true;
  }

  // Called by a version's listener for each request taken, with mutex() held: the law's u
  // when this request is to be answered (one of ours, newer than the last answered), else
  // nullopt.
  template <class Fill>
  std::optional<VecN> answer(const std::string& session_id, std::uint64_t seq, Fill&& fill_view) {
    if (stopped_) return std::nullopt;
    const auto it = sessions_.find(session_id);
    if (it == sessions_.end()) return std::nullopt;  // another controller's session
    Answered& session = it->second;
    // Each instant once, in order: a request written again for a late joiner, the same
    // request on the other version, or one that an earlier answer already covered, is not
    // answered again.
    if (session.any && seq <= session.last_seq) return std::nullopt;
    ControlRequestView view;
    if (!fill_view(view)) return std::nullopt;
    session.any = true;
    session.last_seq = seq;
    try {
      return law_(session.index, view);
    } catch (const std::exception& e) {  // not out of a Fast DDS receive thread
      std::fprintf(stderr, "amsim controller: session %s, seq %llu not answered: %s\n", session_id.c_str(),
                   static_cast<unsigned long long>(seq), e.what());
      return std::nullopt;
    }
  }
  std::mutex& mutex() { return mutex_; }

 private:
  struct Answered {
    std::size_t index = 0;  // in session_ids
    bool any = false;
    std::uint64_t last_seq = 0;
  };
  const SessionLaw& law_;
  std::map<std::string, Answered> sessions_;  // fixed after construction
  std::mutex mutex_;  // Fast DDS may call from more than one receive thread, and two readers
  bool stopped_ = false;
};

// One version's request reader listener: takes its requests as they arrive (in the Fast
// DDS receive thread, so one round trip costs no thread hop on this side) and answers each
// on the same version's command topic. v1 carries exactly 8 coordinates (double[8]); v2 any
// 6 + n (bounded sequences).
template <class RequestType, class CommandType, bool kV2>
class VersionAnswerer final : public fdds::DataReaderListener {
 public:
  VersionAnswerer(RequestAnswerer& answerer, const char* command_topic)
      : answerer_(answerer), command_topic_(command_topic) {
    if constexpr (kV2) command_.u().reserve(kV2MaxCoordinates);  // a command allocates nothing
  }
  void setWriter(fdds::DataWriter* writer) { writer_ = writer; }

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard lock(answerer_.mutex());
    fdds::SampleInfo info;
    while (reader->take_next_sample(&request_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::optional<VecN> u = answerer_.answer(request_.session_id(), request_.seq(), [&](ControlRequestView& view) {
        view.seq = request_.seq();
        view.t = request_.t();
        view.Ts = request_.Ts();
        if constexpr (kV2) {
          const char* why = "";
          std::optional<control::ControlInput> input = controlInputOfV2(request_, why);
          if (!input) {
            std::fprintf(stderr, "amsim controller: a request of session %s (seq %llu) is not consistent: %s\n",
                         request_.session_id().c_str(), static_cast<unsigned long long>(request_.seq()), why);
            return false;
          }
          view.input = *input;
        } else {
          view.input = controlInputOf(request_);
        }
        return true;
      });
      if (!u) continue;
      command_.session_id(request_.session_id());
      command_.seq(request_.seq());
      if constexpr (kV2) {
        command_.u().resize(static_cast<std::size_t>(u->size()));
        for (Eigen::Index i = 0; i < u->size(); ++i) command_.u()[static_cast<std::size_t>(i)] = (*u)[i];
      } else {
        for (std::size_t i = 0; i < kV1Coordinates; ++i) command_.u()[i] = (*u)[static_cast<Eigen::Index>(i)];
      }
      if (!writer_->write(&command_))
        std::fprintf(stderr, "amsim controller: writing the command for seq %llu of session %s on %s failed\n",
                     static_cast<unsigned long long>(request_.seq()), request_.session_id().c_str(), command_topic_);
    }
  }

 private:
  RequestAnswerer& answerer_;
  const char* command_topic_;
  fdds::DataWriter* writer_ = nullptr;
  RequestType request_;
  CommandType command_;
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

bool matched(fdds::DataWriter* writer) {
  fdds::PublicationMatchedStatus status;
  return writer->get_publication_matched_status(status) == ReturnCode_t::RETCODE_OK && status.current_count > 0;
}

}  // namespace

std::vector<std::string> runControlClient(const ControlClientOptions& options, const SessionLaw& law) {
  const std::vector<std::string>& ids = options.session_ids;
  if (ids.empty()) throw fieldError("session", "no session to control", "missing_field");
  std::string note;
  const auto participant_qos = participantQos(options.profile_file, "amsim controller", note);
  if (!note.empty()) std::fprintf(stderr, "amsim controller: %s\n", note.c_str());
  RequestAnswerer answerer(ids, law);
  VersionAnswerer<amsim::ControlRequest, amsim::ControlCommand, false> v1_answerer(answerer, kControlCommandTopic);
  VersionAnswerer<amsim::v2::ControlRequest, amsim::v2::ControlCommand, true> v2_answerer(answerer,
                                                                                       kV2ControlCommandTopic);
  // Declared after the answerers: the participant (and its listener calls) goes first.
  Participant participant =
      Participant::create(static_cast<fdds::DomainId_t>(options.domain), participant_qos);
  if (!participant)
    throw entityUnavailable("a participant on domain " + std::to_string(options.domain));

  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher == nullptr || subscriber == nullptr)
    throw entityUnavailable("the publisher or the subscriber");

  // Both versions: v1 for a server that has only those (--dds-topics v1), v2 for a vehicle
  // that has not 8 coordinates (on v2 only); each request is answered on its own version.
  struct Version {
    const char* request_topic;
    const char* command_topic;
    fdds::TypeSupport request_type;
    fdds::DataReaderListener* listener;
    fdds::DataWriter* command_writer = nullptr;
    fdds::DataReader* request_reader = nullptr;
  };
  Version versions[] = {
      {kControlRequestTopic, kControlCommandTopic, fdds::TypeSupport(new amsim::ControlRequestPubSubType()),
       &v1_answerer},
      {kV2ControlRequestTopic, kV2ControlCommandTopic, fdds::TypeSupport(new amsim::v2::ControlRequestPubSubType()),
       &v2_answerer},
  };
  fdds::TypeSupport command_types[] = {fdds::TypeSupport(new amsim::ControlCommandPubSubType()),
                                       fdds::TypeSupport(new amsim::v2::ControlCommandPubSubType())};
  for (std::size_t v = 0; v < std::size(versions); ++v) {
    Version& version = versions[v];
    version.command_writer = publisher->create_datawriter(
        createTopic(participant.get(), command_types[v], version.command_topic),
        writerQos(publisher, kControlCommandWriterProfile, controlCommandWriterQos(kControlHistoryDepth)));
    if (version.command_writer == nullptr)
      throw entityUnavailable(std::string("the writer of ") + version.command_topic);
  }
  v1_answerer.setWriter(versions[0].command_writer);
  v2_answerer.setWriter(versions[1].command_writer);

  fdds::DataReader* session_reader = subscriber->create_datareader(
      createTopic(participant.get(), fdds::TypeSupport(new amsim::SessionEventPubSubType()), kSessionTopic),
      readerQos(subscriber, kSessionReaderProfile, sessionReaderQos()));
  if (session_reader == nullptr) throw entityUnavailable(std::string("the reader of ") + kSessionTopic);

  // A command written before the server's command reader has matched its writer is lost
  // (the reader is VOLATILE, and a request already answered is not answered again), and
  // discovery may match the request topic first: so a version's requests are read only once
  // its command writer reaches a server (checked below, as the sessions are followed).
  const auto openRequestReaders = [&] {
    for (Version& version : versions) {
      if (version.request_reader != nullptr || !matched(version.command_writer)) continue;
      version.request_reader = subscriber->create_datareader(
          createTopic(participant.get(), version.request_type, version.request_topic),
          readerQos(subscriber, kControlRequestReaderProfile, controlRequestReaderQos(kControlHistoryDepth)),
          version.listener);
      if (version.request_reader == nullptr) throw entityUnavailable(std::string("the reader of ") + version.request_topic);
    }
  };
  std::string names;
  for (const auto& id : ids) names += (names.empty() ? "" : ", ") + id;
  std::fprintf(stderr, "amsim controller: on DDS domain %d for session%s %s\n", options.domain,
               ids.size() > 1 ? "s" : "", names.c_str());

  std::vector<std::string> ends(ids.size());
  std::vector<bool> seen(ids.size(), false);
  bool warned = false, warned_unmatched = false;
  const auto started = std::chrono::steady_clock::now();
  for (;;) {
    openRequestReaders();
    takeEnds(session_reader, ids, ends, seen);
    if (std::all_of(ends.begin(), ends.end(), [](const std::string& e) { return !e.empty(); })) break;
    const bool late = std::chrono::steady_clock::now() - started > kUnseenWarning;
    if (late && !warned_unmatched && versions[0].request_reader == nullptr && versions[1].request_reader == nullptr) {
      std::fprintf(stderr,
                   "amsim controller: no server reads %s or %s on DDS domain %d yet (same profile?); still waiting\n",
                   kControlCommandTopic, kV2ControlCommandTopic, options.domain);
      warned_unmatched = true;
    }
    if (late && !warned) {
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
  for (Version& version : versions)
    if (version.request_reader != nullptr) version.request_reader->set_listener(nullptr);
  answerer.stop();
  participant.close();
  return ends;
}

}  // namespace amsim::dds
