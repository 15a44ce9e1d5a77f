// DDS publishing benchmark, subscriber side: a reliable Fast DDS reader on amsim/state in
// its own process. Latency is receipt time minus the sample's source timestamp, which the
// bridge sets to the moment publishSample was called (same host clock). Counts samples per
// session, gaps in seq (lost samples), and prints one JSON line with p50/p99/max latency.
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"

#include "amsim_idl/amsimPubSubTypes.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iostream>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

class Recorder : public fdds::DataReaderListener {
 public:
  void on_data_available(fdds::DataReader* reader) override {
    amsim::StateSample sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch()).count();
      const std::int64_t sent = static_cast<std::int64_t>(info.source_timestamp.seconds()) * 1'000'000'000 +
                                info.source_timestamp.nanosec();
      std::lock_guard lock(mutex);
      latencies_us.push_back(static_cast<double>(now - sent) * 1e-3);
      auto [it, fresh] = next_seq.try_emplace(sample.session_id(), 0);
      if (sample.seq() != it->second) gaps += sample.seq() > it->second ? sample.seq() - it->second : 0;
      it->second = sample.seq() + 1;
      received.fetch_add(1);
    }
  }
  std::mutex mutex;
  std::vector<double> latencies_us;
  std::unordered_map<std::string, std::uint64_t> next_seq;
  std::uint64_t gaps = 0;
  std::atomic<std::uint64_t> received{0};
};

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DDS publishing benchmark (subscriber)"};
  int domain = 0;
  std::string profile;
  std::uint64_t expected = 0;
  double timeout_s = 60;
  app.add_option("--domain", domain);
  app.add_option("--profile", profile);
  app.add_option("--expect", expected, "samples to wait for");
  app.add_option("--timeout", timeout_s);
  CLI11_PARSE(app, argc, argv);

  std::string note;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant =
      factory->create_participant(domain, amsim::dds::participantQos(profile, "bench subscriber", note));
  fdds::TypeSupport type(new amsim::StateSamplePubSubType());
  type.register_type(participant);
  fdds::Topic* topic = participant->create_topic(amsim::dds::kStateTopic, type.get_type_name(),
                                                 fdds::TOPIC_QOS_DEFAULT);
  // Also match amsim/torque so the publisher sees a complete subscriber (its writes there
  // are part of the measured CPU cost), without recording it.
  fdds::TypeSupport torque_type(new amsim::TorqueSamplePubSubType());
  torque_type.register_type(participant);
  fdds::Topic* torque_topic = participant->create_topic(
      amsim::dds::kTorqueTopic, torque_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  Recorder recorder;
  fdds::DataReader* reader =
      subscriber->create_datareader(topic, amsim::dds::sampleReaderQos(), &recorder);
  subscriber->create_datareader(torque_topic, amsim::dds::sampleReaderQos());

  const auto start = std::chrono::steady_clock::now();
  while (recorder.received.load() < expected &&
         std::chrono::steady_clock::now() - start < std::chrono::duration<double>(timeout_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // final acknowledgements
  reader->set_listener(nullptr);
  std::lock_guard lock(recorder.mutex);
  auto& lat = recorder.latencies_us;
  const std::uint64_t received = recorder.received.load();
  nlohmann::json report = {
      {"received", received},
      {"lost", expected > received ? expected - received : 0},
      {"seq_gaps", recorder.gaps},
      {"latency_us_p50", percentile(lat, 0.50)},
      {"latency_us_p99", percentile(lat, 0.99)},
      {"latency_us_max", lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end())}};
  std::cout << report.dump() << std::endl;
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}
