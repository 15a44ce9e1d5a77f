// DDS publishing benchmark, subscriber side: a reliable Fast DDS reader on amsim/state in
// its own process. Latency is receipt time minus the sample's source timestamp, which the
// bridge sets to the moment publishSample was called (same host clock). Counts samples per
// session, gaps in seq (lost samples), and prints one JSON line with p50/p99/max latency.
// It also reads (and counts) amsim/torque, as a complete subscriber would.
#include "server/dds/qos.hpp"
#include "server/dds/topics.hpp"

#include "amsim_idl/amsimPubSubTypes.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/condition/StatusCondition.hpp>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <thread>
#include <unordered_map>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Takes every available sample of a reader at once. The bench takes from a WaitSet in the
// main thread, not from a listener: a listener runs on the receive thread for every datagram,
// and on a keyed reader each take checks the first sample of every instance (in Fast DDS
// 2.9 with a syscall per check). While a lost datagram is being repaired those samples
// cannot be delivered, so a 100-session listener rescans 100 instances per arriving sample,
// stops draining its socket, loses more, and never catches up.
struct StateRecorder {
  void takeAll(fdds::DataReader* reader) {
    while (reader->take(samples, infos) == ReturnCode_t::RETCODE_OK) {
      const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch()).count();
      for (fdds::LoanableCollection::size_type i = 0; i < samples.length(); ++i) {
        if (infos[i].valid_data) record(samples[i], infos[i], now);
      }
      reader->return_loan(samples, infos);
    }
  }
  void record(const amsim::StateSample& sample, const fdds::SampleInfo& info, std::int64_t now) {
    const std::int64_t sent = static_cast<std::int64_t>(info.source_timestamp.seconds()) * 1'000'000'000 +
                              info.source_timestamp.nanosec();
    latencies_us.push_back(static_cast<double>(now - sent) * 1e-3);
    auto [it, fresh] = next_seq.try_emplace(sample.session_id(), 0);
    if (sample.seq() != it->second) gaps += sample.seq() > it->second ? sample.seq() - it->second : 0;
    it->second = sample.seq() + 1;
    ++received;
  }
  fdds::LoanableSequence<amsim::StateSample> samples;
  fdds::SampleInfoSeq infos;
  std::vector<double> latencies_us;
  std::unordered_map<std::string, std::uint64_t> next_seq;
  std::uint64_t gaps = 0;
  std::uint64_t received = 0;
};

// Reads amsim/torque and only counts it: a subscriber that leaves one topic unread keeps
// every sample of it in its reader history.
struct TorqueCounter {
  void takeAll(fdds::DataReader* reader) {
    while (reader->take(samples, infos) == ReturnCode_t::RETCODE_OK) {
      received += samples.length();
      reader->return_loan(samples, infos);
    }
  }
  fdds::LoanableSequence<amsim::TorqueSample> samples;
  fdds::SampleInfoSeq infos;
  std::uint64_t received = 0;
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
  // Also read amsim/torque so the publisher sees a complete subscriber (its writes there
  // are part of the measured CPU cost); only counted.
  fdds::TypeSupport torque_type(new amsim::TorqueSamplePubSubType());
  torque_type.register_type(participant);
  fdds::Topic* torque_topic = participant->create_topic(
      amsim::dds::kTorqueTopic, torque_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReader* reader = subscriber->create_datareader(topic, amsim::dds::sampleReaderQos());
  fdds::DataReader* torque_reader =
      subscriber->create_datareader(torque_topic, amsim::dds::sampleReaderQos());
  fdds::WaitSet waitset;
  for (fdds::DataReader* r : {reader, torque_reader}) {
    r->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
    waitset.attach_condition(r->get_statuscondition());
  }
  StateRecorder recorder;
  TorqueCounter torque_counter;
  auto drain = [&] {
    recorder.takeAll(reader);
    torque_counter.takeAll(torque_reader);
  };

  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(timeout_s));
  fdds::ConditionSeq active;
  while (recorder.received < expected && std::chrono::steady_clock::now() < deadline) {
    waitset.wait(active, eprosima::fastrtps::Duration_t(0, 100'000'000));
    drain();
  }
  // Keep reading briefly so the final acknowledgements go out before the reader leaves.
  const auto linger = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  while (std::chrono::steady_clock::now() < linger) {
    waitset.wait(active, eprosima::fastrtps::Duration_t(0, 50'000'000));
    drain();
  }
  auto& lat = recorder.latencies_us;
  const std::uint64_t received = recorder.received;
  nlohmann::json report = {
      {"received", received},
      {"torque_received", torque_counter.received},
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
