#include "server/dds/echo_command.hpp"
#include "server/dds/dds_error.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/endpoints.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"
#include "server/log/log.hpp"

#include "amsim_idl/amsimPubSubTypes.h"
#include "amsim_idl/amsim_ros2PubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

volatile std::sig_atomic_t g_stop_requested = 0;
void requestStop(int) { g_stop_requested = 1; }

struct EchoOptions {
  std::string topic = "state";
  std::string session;
  int domain = 0;
  std::string profile;
  bool ros2 = false;
  std::uint64_t count = 0;  // 0 = until interrupted
  double timeout_s = 0;     // 0 = no limit
  bool disposals = false;   // also print a line when a session's instance is disposed
};

// Prints each received sample of type T as one JSON line; counts what it printed.
template <class T>
class EchoListener : public fdds::DataReaderListener {
 public:
  using ToJson = std::function<nlohmann::ordered_json(const T&)>;
  EchoListener(std::string topic, std::string session, ToJson to_json, bool disposals)
      : topic_(std::move(topic)), session_(std::move(session)), to_json_(std::move(to_json)),
        disposals_(disposals) {}

  void on_data_available(fdds::DataReader* reader) override {
    T sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) {
        if (disposals_ && info.instance_state == fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) printDisposal(info);
        continue;
      }
      // Fast DDS 2.9 has no get_key_value: a dispose (which carries no data) is named by
      // the session its instance last had.
      if (disposals_) sessions_[info.instance_handle] = sample.session_id();
      if (!session_.empty() && sample.session_id() != session_) continue;
      nlohmann::ordered_json line = {{"topic", topic_}};
      line.update(to_json_(sample));
      print(line);
      printed_.fetch_add(1);
    }
  }

  // {"topic", "session_id", "instance_state": "disposed"}: the session has ended.
  void printDisposal(const fdds::SampleInfo& info) {
    const auto known = sessions_.find(info.instance_handle);
    if (known == sessions_.end()) return;  // a session this reader never saw a sample of
    const std::string id = known->second;
    sessions_.erase(known);
    if (!session_.empty() && id != session_) return;
    print(nlohmann::ordered_json{{"topic", topic_}, {"session_id", id}, {"instance_state", "disposed"}});
  }

  static void print(const nlohmann::ordered_json& line) {
    const std::string text = line.dump();
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
  }

  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& status) override {
    std::fprintf(stderr, "dds-echo: %s matched %d writer(s)\n", topic_.c_str(),
                 status.current_count);
  }

  std::uint64_t printed() const { return printed_.load(); }

 private:
  std::string topic_;
  std::string session_;
  ToJson to_json_;
  std::atomic<std::uint64_t> printed_{0};
  const bool disposals_;
  std::map<fdds::InstanceHandle_t, std::string> sessions_;  // listener thread only
};

template <class T>
int echo(const EchoOptions& options, fdds::TypeSupport type, const char* topic_name,
         const fdds::DataReaderQos& builtin_qos, const char* profile,
         typename EchoListener<T>::ToJson to_json) {
  std::string note;
  const auto participant_qos = participantQos(options.profile, "amsim dds-echo", note);
  if (!note.empty()) std::fprintf(stderr, "%s\n", note.c_str());
  // Deletes the reader, subscriber and topic, then the participant, when echo() returns.
  Participant participant =
      Participant::create(static_cast<fdds::DomainId_t>(options.domain), participant_qos);
  if (!participant) {
    throw entityUnavailable("a participant on domain " + std::to_string(options.domain));
  }
  fdds::Topic* topic = createTopic(participant.get(), type, topic_name);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (subscriber == nullptr) throw entityUnavailable("the subscriber");
  EchoListener<T> listener(topic_name, options.session, std::move(to_json), options.disposals);
  fdds::DataReader* reader = subscriber->create_datareader(topic, readerQos(subscriber, profile, builtin_qos), &listener);
  if (reader == nullptr) throw entityUnavailable(std::string("the reader of ") + topic_name);
  std::fprintf(stderr, "dds-echo: subscribed to %s (%s) on domain %d\n", topic_name,
               type.get_type_name().c_str(), options.domain);

  std::signal(SIGINT, requestStop);
  std::signal(SIGTERM, requestStop);
  const auto started = std::chrono::steady_clock::now();
  int exit_code = 0;
  while (g_stop_requested == 0) {
    if (options.count > 0 && listener.printed() >= options.count) break;
    if (options.timeout_s > 0 &&
        std::chrono::steady_clock::now() - started >
            std::chrono::duration<double>(options.timeout_s)) {
      if (options.count > 0) {
        std::fprintf(stderr, "dds-echo: timed out after %g s with %llu of %llu samples\n",
                     options.timeout_s, static_cast<unsigned long long>(listener.printed()),
                     static_cast<unsigned long long>(options.count));
        exit_code = 1;
      }
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Stop callbacks before the listener goes out of scope, then stay matched a moment so the
  // writer's next heartbeat gets our final acknowledgement (a writer waiting for acks would
  // otherwise wait for this participant's lease to expire).
  reader->set_listener(nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  return exit_code;
}

int runEcho(const EchoOptions& options) {
  namespace ros2 = amsim::msg::dds_;
  if (options.topic == "state") {
    if (options.ros2) {
      return echo<ros2::StateSample_>(options, fdds::TypeSupport(new ros2::StateSample_PubSubType()),
                                      kRos2StateTopic, sampleReaderQos(), kSampleReaderProfile,
                                      stateToJson<ros2::StateSample_>);
    }
    return echo<amsim::StateSample>(options, fdds::TypeSupport(new amsim::StateSamplePubSubType()),
                                    kStateTopic, sampleReaderQos(), kSampleReaderProfile,
                                    stateToJson<amsim::StateSample>);
  }
  if (options.topic == "torque") {
    if (options.ros2) {
      return echo<ros2::TorqueSample_>(options,
                                       fdds::TypeSupport(new ros2::TorqueSample_PubSubType()),
                                       kRos2TorqueTopic, sampleReaderQos(), kSampleReaderProfile,
                                       torqueToJson<ros2::TorqueSample_>);
    }
    return echo<amsim::TorqueSample>(options,
                                     fdds::TypeSupport(new amsim::TorqueSamplePubSubType()),
                                     kTorqueTopic, sampleReaderQos(), kSampleReaderProfile,
                                     torqueToJson<amsim::TorqueSample>);
  }
  if (options.ros2) {
    return echo<ros2::SessionEvent_>(options, fdds::TypeSupport(new ros2::SessionEvent_PubSubType()),
                                     kRos2SessionTopic, sessionReaderQos(), kSessionReaderProfile,
                                     eventToJson<ros2::SessionEvent_>);
  }
  return echo<amsim::SessionEvent>(options, fdds::TypeSupport(new amsim::SessionEventPubSubType()),
                                   kSessionTopic, sessionReaderQos(), kSessionReaderProfile,
                                   eventToJson<amsim::SessionEvent>);
}

}  // namespace

void addEchoCommand(CLI::App& app) {
  auto options = std::make_shared<EchoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "dds-echo", "Subscribe to an amsim DDS topic and print its samples as JSON lines");
  cmd->add_option("--topic", options->topic, "amsim/<topic> to read")
      ->check(CLI::IsMember({"state", "torque", "session"}))
      ->capture_default_str();
  cmd->add_option("--session", options->session, "only print this session's samples");
  cmd->add_option("--domain", options->domain, "DDS domain id")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  cmd->add_option("--profile", options->profile,
                  "Fast DDS XML profile file (default: FASTRTPS_DEFAULT_PROFILES_FILE)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--ros2", options->ros2, "read the ROS 2 mirror topic rt/amsim/<topic>");
  cmd->add_option("--count", options->count, "exit after printing this many samples");
  cmd->add_flag("--disposals", options->disposals,
                "also print {\"topic\", \"session_id\", \"instance_state\": \"disposed\"} when a session ends "
                "(its instance is disposed; not counted by --count)");
  cmd->add_option("--timeout", options->timeout_s,
                  "exit after this many seconds (status 1 if --count was not reached)")
      ->check(CLI::NonNegativeNumber);
  cmd->callback([options] {
    int code = 0;
    try {
      code = runEcho(*options);
    } catch (const std::exception& e) {
      log::shutdown();
      std::cerr << "amsim dds-echo: " << e.what() << "\n";
      throw CLI::RuntimeError(1);
    }
    // The participant is gone: a failed teardown step it logged reaches stderr before exit.
    log::shutdown();
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace amsim::dds
