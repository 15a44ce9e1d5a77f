#include "server/dds/dds_bridge.hpp"
#include "server/dds/dds_error.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/endpoints.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/sample_queue.hpp"
#include "server/dds/topics.hpp"
#include "server/log/log.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/thread_priority.hpp"
#include "sim/core/error.hpp"

#include "amsim_idl/amsimPubSubTypes.h"
#include "amsim_idl/amsim_ros2PubSubTypes.h"
#include "amsim_idl/amsim_ros2_v2PubSubTypes.h"
#include "amsim_idl/amsim_v2PubSubTypes.h"

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <shared_mutex>
#include <stdexcept>
#include <thread>
#include <unordered_set>
#include <utility>
#include <vector>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Frees the strings' buffers. Assigning an empty string would not: libstdc++'s move
// assignment from a short (in-place) string copies its characters and keeps the target's
// heap buffer, so only a swap with a fresh string gives the buffer back.
void releaseStrings(SessionEventInfo& event) {
  for (std::string* s : {&event.session_id, &event.state, &event.controller, &event.message, &event.metrics_json}) {
    std::string().swap(*s);
  }
}

std::int64_t wallClockNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

eprosima::fastrtps::Time_t toDdsTime(std::int64_t ns) {
  return eprosima::fastrtps::Time_t(static_cast<std::int32_t>(ns / 1'000'000'000),
                                    static_cast<std::uint32_t>(ns % 1'000'000'000));
}

// The writer thread takes this many queued items per lock.
constexpr std::size_t kBatchSize = 256;

// Queue slots kept for the ends of sessions, so that a queue full of samples never loses one
// (an end that does not fit even there waits in Impl::pending_retires).
constexpr std::size_t kReservedSlots = 1024;

// Total time the bridge's destructor may spend writing what is still queued and waiting for
// acknowledgements, before it unmatches the readers and deletes the entities.
constexpr std::chrono::milliseconds kShutdownBudget{1000};

// A partition no amsim reader uses; the publisher moves there when the bridge closes.
constexpr const char* kClosingPartition = "amsim.closing";

eprosima::fastrtps::Duration_t toDdsDuration(std::chrono::steady_clock::duration d) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(d).count();
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(ns / 1'000'000'000),
                                        static_cast<std::uint32_t>(ns % 1'000'000'000));
}

}  // namespace

struct DdsBridge::Impl {
  // Counts the readers of the control-request writers and wakes the notifier thread (the
  // handler is not called from here: Fast DDS calls this with its discovery locks held).
  struct RequestReadersListener final : fdds::DataWriterListener {
    Impl* impl = nullptr;
    void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& status) override {
      impl->requestReadersChanged(status.current_count_change > 0);
    }
  };

  // Takes every ControlCommand there is, all sessions' at once (loaned sequences: one take
  // visits every instance of the keyed reader, so taking one sample at a time would cost
  // a pass over all sessions per command and fall behind with many), and hands each to
  // the handler.
  template <class CommandType>
  struct CommandListener final : fdds::DataReaderListener {
    Impl* impl = nullptr;
    std::mutex take_mutex;  // Fast DDS may call from more than one receive thread
    fdds::LoanableSequence<CommandType> samples;
    fdds::SampleInfoSeq infos;
    void on_data_available(fdds::DataReader* reader) override {
      std::lock_guard take_lock(take_mutex);
      std::shared_lock handler_lock(impl->handler_mutex);
      while (reader->take(samples, infos) == ReturnCode_t::RETCODE_OK) {
        for (fdds::LoanableCollection::size_type i = 0; i < infos.length(); ++i) {
          if (!infos[i].valid_data || !impl->handler.command) continue;
          const CommandType& c = samples[i];
          impl->handler.command(c.session_id(), c.seq(), c.u().data(), c.u().size());
        }
        reader->return_loan(samples, infos);
      }
    }
  };

  // Counts the readers matched on one sample writer. Sample topics are volatile, so a sample
  // written while no reader is matched reaches nobody, ever: the bridge does not write it
  // (a write costs Fast DDS tens of microseconds, most of it returning the change to its
  // pool, which is the same whether anyone listens or not).
  struct SampleReadersListener final : fdds::DataWriterListener {
    std::atomic<int> readers{0};
    void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& status) override {
      readers.store(status.current_count, std::memory_order_relaxed);
    }
    bool any() const { return readers.load(std::memory_order_relaxed) > 0; }
  };

  // One set of the bridge's sample and control endpoints, by role: one version's native
  // topics (v1, v2), or their ROS 2 mirrors (the same roles under "rt/" names, in ROS 2's
  // types). A set that was not created has null endpoints; only v2 sets have a vehicle.
  struct TopicSet {
    fdds::DataWriter* state_writer = nullptr;
    fdds::DataWriter* torque_writer = nullptr;
    fdds::DataWriter* vehicle_writer = nullptr;
    fdds::DataWriter* request_writer = nullptr;
    fdds::DataReader* command_reader = nullptr;
    SampleReadersListener state_readers, torque_readers;
    bool anySampleReaders() const { return state_readers.any() || torque_readers.any(); }
  };
  // What tells the sets apart: their topic names and their control topics' history.
  struct TopicSetSpec {
    const char* state_topic;
    const char* torque_topic;
    const char* vehicle_topic;  // nullptr: none (v1)
    const char* request_topic;
    const char* command_topic;
    int control_depth;  // per-instance history of the control topics
  };
  // Whether the writer exists (its set was created) and has a reader now.
  static bool reads(const fdds::DataWriter* writer, const SampleReadersListener& readers) {
    return writer != nullptr && readers.any();
  }

  // Owns the publisher, the writers and the topics below (deleted with the participant).
  Participant participant;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  TopicSet v1, v1_ros2, v2, v2_ros2;
  // amsim/session (and its mirror) is not versioned: its type carries no coordinates.
  fdds::DataWriter* session_writer = nullptr;
  fdds::DataWriter* ros2_session_writer = nullptr;
  bool v2_enabled = false;
  RequestReadersListener request_listener;
  CommandListener<amsim::ControlCommand> command_listener;
  CommandListener<amsim::msg::dds_::ControlCommand_> ros2_command_listener;
  CommandListener<amsim::v2::ControlCommand> v2_command_listener;
  CommandListener<amsim::msg::dds_::ControlCommandV2_> v2_ros2_command_listener;

  // The control handler; shared by the command listeners, exclusive to replace it.
  std::shared_mutex handler_mutex;
  ControlHandler handler;
  std::atomic<bool> controller_matched{false};
  // Request-reader changes, handed from the listener to the notifier thread.
  std::mutex notify_mutex;
  std::condition_variable notify_cv;
  bool notify_pending = false, notify_joined = false, notify_stop = false;
  std::thread notifier_thread;
  std::string note;
  std::unordered_set<const fdds::DataWriter*> reported_failures;  // writer thread only

  SampleQueue queue;
  std::thread writer_thread;
  // steady_clock time (ns since its epoch) after which queued items are dropped instead of
  // written; 0 = never. Set by the destructor to bound the final drain.
  std::atomic<std::int64_t> discard_after_ns{0};

  // What every session's counts add up to (the sessions' own are in their SessionTraffic).
  SessionTraffic totals{""};
  // Ends (Retire, Forget) that did not fit in the queue's reserved slots: handled after the
  // next batch.
  std::mutex pending_mutex;
  struct PendingItem {
    QueuedItem::Kind kind;
    SessionRef session;
    std::uint64_t seq;
  };
  std::vector<PendingItem> pending_ends;

  // Reused by the writer thread only.
  amsim::StateSample state;
  amsim::TorqueSample torque;
  amsim::SessionEvent event;
  amsim::msg::dds_::StateSample_ ros2_state;
  amsim::msg::dds_::TorqueSample_ ros2_torque;
  amsim::msg::dds_::SessionEvent_ ros2_event;
  amsim::v2::StateSample v2_state;
  amsim::v2::TorqueSample v2_torque;
  amsim::v2::Vehicle v2_vehicle;
  amsim::msg::dds_::StateSampleV2_ v2_ros2_state;
  amsim::msg::dds_::TorqueSampleV2_ v2_ros2_torque;
  amsim::msg::dds_::VehicleV2_ v2_ros2_vehicle;

  explicit Impl(std::size_t capacity) : queue(capacity, kReservedSlots) {
    request_listener.impl = this;
    command_listener.impl = this;
    ros2_command_listener.impl = this;
    v2_command_listener.impl = this;
    v2_ros2_command_listener.impl = this;
    // Reserved at their bounds once: filling them for any session then allocates nothing.
    reserveStateV2(v2_state);
    reserveTorqueV2(v2_torque);
    reserveStateV2(v2_ros2_state);
    reserveTorqueV2(v2_ros2_torque);
  }

  void requestReadersChanged(bool joined) {
    {
      std::lock_guard lock(notify_mutex);
      notify_pending = true;
      notify_joined = notify_joined || joined;
    }
    notify_cv.notify_one();
  }

  int requestReaders() const {
    int count = 0;
    for (fdds::DataWriter* writer : {v1.request_writer, v1_ros2.request_writer, v2.request_writer, v2_ros2.request_writer}) {
      if (writer == nullptr) continue;
      fdds::PublicationMatchedStatus status;
      writer->get_publication_matched_status(status);
      count += status.current_count;
    }
    return count;
  }

  void notifierLoop() {
    std::unique_lock lock(notify_mutex);
    for (;;) {
      notify_cv.wait(lock, [&] { return notify_pending || notify_stop; });
      if (notify_stop) return;
      const bool joined = notify_joined;
      notify_pending = notify_joined = false;
      lock.unlock();
      // Set before the handler runs, so a session created meanwhile reads the new value.
      const bool matched = requestReaders() > 0;
      controller_matched.store(matched);
      {
        std::shared_lock handler_lock(handler_mutex);
        if (handler.readers_changed) handler.readers_changed(matched, joined);
      }
      lock.lock();
    }
  }

  void stopControl() {
    {
      std::unique_lock handler_lock(handler_mutex);
      handler = {};
    }
    if (notifier_thread.joinable()) {
      {
        std::lock_guard lock(notify_mutex);
        notify_stop = true;
      }
      notify_cv.notify_one();
      notifier_thread.join();
    }
  }

  ~Impl() {
    stopControl();
    // Everything below shares one budget, so that shutting down stays bounded whatever the
    // readers do: a stalled or lagging reliable reader makes every one of these steps slow.
    const auto deadline = std::chrono::steady_clock::now() + kShutdownBudget;
    if (writer_thread.joinable()) {
      // The writer thread writes what is queued until the deadline and drops the rest.
      discard_after_ns.store(deadline.time_since_epoch().count());
      queue.close();
      writer_thread.join();
    }
    if (!participant) return;
    // Give reliable readers a bounded chance to acknowledge the tail of every session (a
    // RETCODE_TIMEOUT here is the budget doing its job, not a failure).
    for (fdds::DataWriter* writer : writers()) {
      const auto left = deadline - std::chrono::steady_clock::now();
      if (left <= std::chrono::steady_clock::duration::zero()) break;
      const ReturnCode_t code = writer->wait_for_acknowledgments(toDdsDuration(left));
      if (code != ReturnCode_t::RETCODE_OK && code != ReturnCode_t::RETCODE_TIMEOUT) {
        logTeardownFailure("wait_for_acknowledgments", participant.get(), code,
                           writer->get_topic()->get_name());
      }
    }
    if (publisher != nullptr) unmatchReaders();
    // Deletes the writers, the publisher and the topics, then the participant.
    participant.close();
  }

  // Makes every matched reader unmatch before the writers are deleted. A reader that lags
  // leaves a writer with a long list of unacknowledged samples, and Fast DDS 2.9 then spends
  // its heartbeats building GAPs over the whole history while holding the writer's lock, so
  // deleting a writer waited more than 40 s in the benchmark. Unmatching discards that list
  // at once; moving the publisher to a partition no reader asks for unmatches them from here.
  void unmatchReaders() {
    fdds::PublisherQos qos = publisher->get_qos();
    qos.partition().clear();
    qos.partition().push_back(kClosingPartition);
    const ReturnCode_t code = publisher->set_qos(qos);
    // The entities are deleted anyway; only that deletion may then be slow.
    if (code != ReturnCode_t::RETCODE_OK) logTeardownFailure("unmatch_readers", participant.get(), code);
  }

  std::vector<fdds::DataWriter*> writers() const {
    std::vector<fdds::DataWriter*> all;
    for (fdds::DataWriter* w : {v1.state_writer, v1.torque_writer, session_writer,
                                v1_ros2.state_writer, v1_ros2.torque_writer, ros2_session_writer,
                                v1.request_writer, v1_ros2.request_writer,
                                v2.state_writer, v2.torque_writer, v2.vehicle_writer, v2.request_writer,
                                v2_ros2.state_writer, v2_ros2.torque_writer, v2_ros2.vehicle_writer,
                                v2_ros2.request_writer}) {
      if (w != nullptr) all.push_back(w);
    }
    return all;
  }

  fdds::DataWriter* makeWriter(fdds::TypeSupport type, const char* topic_name,
                               const char* profile, const fdds::DataWriterQos& builtin,
                               fdds::DataWriterListener* listener = nullptr) {
    fdds::Topic* topic = createTopic(participant.get(), type, topic_name);
    fdds::DataWriter* writer = publisher->create_datawriter(topic, writerQos(publisher, profile, builtin), listener);
    if (writer == nullptr) {
      throw entityUnavailable(std::string("the writer of ") + topic_name + " (inconsistent QoS in profile '" + profile +
                              "'?)");
    }
    return writer;
  }

  fdds::DataReader* makeReader(fdds::TypeSupport type, const char* topic_name, const char* profile,
                               const fdds::DataReaderQos& builtin, fdds::DataReaderListener* listener) {
    fdds::Topic* topic = createTopic(participant.get(), type, topic_name);
    fdds::DataReader* reader = subscriber->create_datareader(topic, readerQos(subscriber, profile, builtin), listener);
    if (reader == nullptr) {
      throw entityUnavailable(std::string("the reader of ") + topic_name + " (inconsistent QoS in profile '" + profile +
                              "'?)");
    }
    return reader;
  }

  // A set's sample writers (on the publisher), and its vehicle writer when the spec names
  // one; the sample writers count their readers, so that nothing is written to a topic
  // nobody reads.
  void createSampleTopics(TopicSet& set, const TopicSetSpec& spec, fdds::TypeSupport state_type,
                          fdds::TypeSupport torque_type, fdds::TypeSupport vehicle_type = {}) {
    set.state_writer = makeWriter(state_type, spec.state_topic, kStateWriterProfile, sampleWriterQos(), &set.state_readers);
    set.torque_writer =
        makeWriter(torque_type, spec.torque_topic, kTorqueWriterProfile, sampleWriterQos(), &set.torque_readers);
    if (spec.vehicle_topic != nullptr)
      set.vehicle_writer = makeWriter(vehicle_type, spec.vehicle_topic, kVehicleWriterProfile, vehicleWriterQos());
  }

  // A set's control request writer and command reader (the subscriber must exist).
  void createControlTopics(TopicSet& set, const TopicSetSpec& spec, fdds::TypeSupport request_type,
                           fdds::TypeSupport command_type, fdds::DataReaderListener* command_listener) {
    set.request_writer = makeWriter(request_type, spec.request_topic, kControlRequestWriterProfile,
                                    controlRequestWriterQos(spec.control_depth), &request_listener);
    set.command_reader = makeReader(command_type, spec.command_topic, kControlCommandReaderProfile,
                                    controlCommandReaderQos(spec.control_depth), command_listener);
  }

  // Writes one sample; the first failure of each writer is reported once on stderr (a
  // failing write means a QoS or resource-limit problem, not a transient condition).
  bool write(fdds::DataWriter* writer, void* data, const eprosima::fastrtps::Time_t& stamp) {
    const ReturnCode_t code = writer->write_w_timestamp(data, fdds::HANDLE_NIL, stamp);
    if (code == ReturnCode_t::RETCODE_OK) return true;
    if (reported_failures.insert(writer).second) {
      std::fprintf(stderr, "DDS: write on %s failed (return code %d); counting drops\n",
                   writer->get_topic()->get_name().c_str(), static_cast<int>(code()));
    }
    return false;
  }

  // True while some sample writer has a reader: otherwise a sample is not even queued.
  bool anySampleReader() const {
    return v1.anySampleReaders() || v1_ros2.anySampleReaders() || v2.anySampleReaders() ||
           v2_ros2.anySampleReaders();
  }

  // Adds to one of a session's counts and to the same total.
  void count(std::atomic<std::uint64_t> SessionTraffic::*counter, SessionTraffic& session,
             std::uint64_t n = 1) {
    (session.*counter).fetch_add(n, std::memory_order_relaxed);
    (totals.*counter).fetch_add(n, std::memory_order_relaxed);
  }

  // One role's outcome (state or torque) over the native topics of both versions, counted
  // once per sample: written when some topic had a reader and no write failed, dropped when
  // a write failed, unmatched when no topic had a reader.
  struct RoleOutcome {
    bool read = false, ok = true;
    void add(bool written) { read = true; ok = ok && written; }
  };
  void countRole(SessionTraffic& session, std::atomic<std::uint64_t> SessionTraffic::*written,
                 const RoleOutcome& outcome) {
    if (!outcome.read) count(&SessionTraffic::unmatched, session);
    else count(outcome.ok ? written : &SessionTraffic::dropped, session);
  }

  void writeSample(const QueuedItem& item) {
    SessionTraffic& session = *item.session;
    const std::string& id = session.session_id;
    const auto stamp = toDdsTime(item.enqueued_ns);
    const sim::Sample& s = item.sample;
    // Version 1 carries 8 coordinates, exactly as before; any other session is on v2 only.
    const bool on_v1 = fitsV1(s);
    RoleOutcome state_outcome, torque_outcome;
    if (on_v1 && reads(v1.state_writer, v1.state_readers)) {
      fillState(state, id, item.seq, s);
      state_outcome.add(write(v1.state_writer, &state, stamp));
    }
    if (reads(v2.state_writer, v2.state_readers)) {
      fillStateV2(v2_state, id, item.seq, s);
      state_outcome.add(write(v2.state_writer, &v2_state, stamp));
    }
    if (on_v1 && reads(v1.torque_writer, v1.torque_readers)) {
      fillTorque(torque, id, item.seq, s);
      torque_outcome.add(write(v1.torque_writer, &torque, stamp));
    }
    if (reads(v2.torque_writer, v2.torque_readers)) {
      fillTorqueV2(v2_torque, id, item.seq, s);
      torque_outcome.add(write(v2.torque_writer, &v2_torque, stamp));
    }
    countRole(session, &SessionTraffic::state, state_outcome);
    countRole(session, &SessionTraffic::torque, torque_outcome);
    // The ROS 2 mirrors are not counted (they carry the same samples).
    if (on_v1 && reads(v1_ros2.state_writer, v1_ros2.state_readers)) {
      fillState(ros2_state, id, item.seq, s);
      write(v1_ros2.state_writer, &ros2_state, stamp);
    }
    if (on_v1 && reads(v1_ros2.torque_writer, v1_ros2.torque_readers)) {
      fillTorque(ros2_torque, id, item.seq, s);
      write(v1_ros2.torque_writer, &ros2_torque, stamp);
    }
    if (reads(v2_ros2.state_writer, v2_ros2.state_readers)) {
      fillStateV2(v2_ros2_state, id, item.seq, s);
      write(v2_ros2.state_writer, &v2_ros2_state, stamp);
    }
    if (reads(v2_ros2.torque_writer, v2_ros2.torque_readers)) {
      fillTorqueV2(v2_ros2_torque, id, item.seq, s);
      write(v2_ros2.torque_writer, &v2_ros2_torque, stamp);
    }
  }

  // A session's first sample: writes its vehicle (transient-local, so late joiners get it
  // too) and says once when the session is not on v1.
  void describeSession(const QueuedItem& item) {
    const SessionTraffic& session = *item.session;
    const auto coordinates = static_cast<std::size_t>(item.seq);
    if (coordinates != kV1Coordinates) {
      if (v2_enabled) {
        log::info("dds_v2_only", {{"session_id", session.session_id},
                                  {"coordinates", coordinates},
                                  {"note", "published on amsim/v2/* only: the v1 topics carry 8 coordinates"}});
      } else {
        log::warn("dds_samples_unpublished",
                  {{"session_id", session.session_id},
                   {"coordinates", coordinates},
                   {"note", "not published on DDS: the v1 topics carry 8 coordinates (--dds-topics v1)"}});
      }
    }
    if (v2.vehicle_writer == nullptr) return;
    const VehicleDescription* vehicle = &session.vehicle;
    VehicleDescription guessed;
    if (vehicle->names.size() != coordinates) {
      if (!vehicle->empty()) {
        log::warn("dds_vehicle_mismatch", {{"session_id", session.session_id},
                                           {"names", vehicle->names.size()},
                                           {"coordinates", coordinates}});
      }
      try {
        guessed = guessVehicleFromSampleSize(coordinates);
      } catch (const std::exception& e) {
        log::warn("dds_vehicle_unknown", {{"session_id", session.session_id}, {"error", e.what()}});
        return;
      }
      vehicle = &guessed;
    }
    const auto stamp = toDdsTime(item.enqueued_ns);
    fillVehicle(v2_vehicle, session.session_id, *vehicle);
    write(v2.vehicle_writer, &v2_vehicle, stamp);
    if (v2_ros2.vehicle_writer != nullptr) {
      fillVehicle(v2_ros2_vehicle, session.session_id, *vehicle);
      write(v2_ros2.vehicle_writer, &v2_ros2_vehicle, stamp);
    }
  }

  template <class EventType>
  void fillEvent(EventType& out, const QueuedItem& item) {
    out.session_id(item.session->session_id);
    out.seq(item.seq);
    out.t(item.event.t);
    out.state(item.event.state);
    out.controller(item.event.controller);
    out.message(item.event.message);
    out.metrics_json(item.event.metrics_json);
  }

  void writeEvent(const QueuedItem& item) {
    const auto stamp = toDdsTime(item.enqueued_ns);
    fillEvent(event, item);
    count(write(session_writer, &event, stamp) ? &SessionTraffic::events : &SessionTraffic::dropped,
          *item.session);
    if (ros2_session_writer != nullptr) {
      fillEvent(ros2_event, item);
      write(ros2_session_writer, &ros2_event, stamp);
    }
  }

  void writerLoop() {
    std::vector<QueuedItem> batch(kBatchSize);
    while (const std::size_t n = queue.popBatch(batch)) {
      for (std::size_t i = 0; i < n; ++i) {
        QueuedItem& item = batch[i];
        if (pastDiscardDeadline()) {
          // Closing: the participant and its instances go away whole.
          const bool data = item.kind == QueuedItem::Kind::Sample || item.kind == QueuedItem::Kind::Event;
          if (data) count(&SessionTraffic::dropped, *item.session);
        } else if (item.kind == QueuedItem::Kind::Retire || item.kind == QueuedItem::Kind::Forget ||
                   item.kind == QueuedItem::Kind::Describe) {
          handleReserved(item);
        } else if (item.kind == QueuedItem::Kind::Sample) {
          writeSample(item);
        } else {
          writeEvent(item);
        }
        item.session->handled.fetch_add(1, std::memory_order_release);
        totals.handled.fetch_add(1, std::memory_order_relaxed);
        item.session.reset();  // an ended session's counts go with the session
        // An event's strings (its metrics JSON is over a kilobyte) are not kept for reuse:
        // slots circulate through the whole queue, and every slot would end up holding
        // an event's capacity (some 30 MB at the default capacity) for the rare event.
        if (item.kind == QueuedItem::Kind::Event) releaseStrings(item.event);
      }
      std::vector<PendingItem> overflow;
      {
        std::lock_guard lock(pending_mutex);
        overflow.swap(pending_ends);
      }
      for (const PendingItem& pending : overflow) {
        QueuedItem item;
        item.kind = pending.kind;
        item.session = pending.session;
        item.seq = pending.seq;
        item.enqueued_ns = wallClockNs();
        handleReserved(item);
        pending.session->handled.fetch_add(1, std::memory_order_release);
        totals.handled.fetch_add(1, std::memory_order_relaxed);
      }
      queue.markHandled(n);
    }
  }

  // The items of the reserved slots, which are never dropped.
  void handleReserved(const QueuedItem& item) {
    if (item.kind == QueuedItem::Kind::Retire) retireSession(item.session->session_id);
    else if (item.kind == QueuedItem::Kind::Forget) forgetSession(item.session->session_id);
    else describeSession(item);
  }

  // Disposing tells readers the session is gone (NOT_ALIVE_DISPOSED); unregistering then
  // releases the instance's history in the writer, so ended sessions cost the bridge nothing.
  template <class KeyType>
  void retireInstance(fdds::DataWriter* writer, const std::string& session_id) {
    if (writer == nullptr) return;
    KeyType key;
    key.session_id(session_id);
    // HANDLE_NIL: the key names the instance (Fast DDS 2.9 has no lookup_instance). An
    // instance never written (a topic nobody read) is refused, which is fine: there is
    // nothing to dispose.
    if (writer->dispose(&key, fdds::HANDLE_NIL) != ReturnCode_t::RETCODE_OK) return;
    writer->unregister_instance(&key, fdds::HANDLE_NIL);
  }

  // The end of a session: its sample and request instances. Its amsim/session instance
  // stays (transient-local: late joiners learn how the session ended) until forgotten.
  void retireSession(const std::string& session_id) {
    retireInstance<amsim::StateSample>(v1.state_writer, session_id);
    retireInstance<amsim::TorqueSample>(v1.torque_writer, session_id);
    retireInstance<amsim::ControlRequest>(v1.request_writer, session_id);
    retireInstance<amsim::v2::StateSample>(v2.state_writer, session_id);
    retireInstance<amsim::v2::TorqueSample>(v2.torque_writer, session_id);
    retireInstance<amsim::v2::ControlRequest>(v2.request_writer, session_id);
  }

  // A session dropped from the server: its last events go too. Only unregistered, not
  // disposed: Fast DDS 2.9 names the instance of either by its key hash alone, an MD5 for a
  // string key that Cyclone DDS cannot map back, and a Cyclone reader of this transient-
  // local topic that joins later is then handed the unregistration and stalls on it.
  // Its vehicle (transient-local for the same reason) goes the same way.
  void forgetSession(const std::string& session_id) {
    amsim::SessionEvent key;
    key.session_id(session_id);
    session_writer->unregister_instance(&key, fdds::HANDLE_NIL);
    if (v2.vehicle_writer != nullptr) {
      amsim::v2::Vehicle vehicle_key;
      vehicle_key.session_id(session_id);
      v2.vehicle_writer->unregister_instance(&vehicle_key, fdds::HANDLE_NIL);
    }
  }

  bool pastDiscardDeadline() const {
    const std::int64_t after = discard_after_ns.load(std::memory_order_relaxed);
    return after != 0 && std::chrono::steady_clock::now().time_since_epoch().count() > after;
  }

  // Queues the end of a session (Retire or Forget) or its description (Describe, `seq` =
  // its coordinates) in the reserved slots; never lost.
  void enqueueReserved(QueuedItem::Kind kind, const SessionRef& session, std::uint64_t seq = 0) {
    // Counted as queued first, so `pending` never reads 0 while the end is on its way.
    session->queued.fetch_add(1, std::memory_order_relaxed);
    totals.queued.fetch_add(1, std::memory_order_relaxed);
    const bool queued = queue.push(
        [&](QueuedItem& slot) {
          slot.kind = kind;
          slot.session = session;
          slot.seq = seq;
          slot.enqueued_ns = wallClockNs();
        },
        /*reserved=*/true);
    if (!queued) {
      std::lock_guard lock(pending_mutex);
      pending_ends.push_back({kind, session, seq});
    }
  }

  // Queues one item of a session; false (and a drop counted) when the queue is full.
  template <class Fill>
  bool enqueue(const SessionRef& session, Fill&& fill) {
    const std::int64_t now = wallClockNs();
    const bool queued = queue.push([&](QueuedItem& slot) {
      slot.session = session;
      slot.enqueued_ns = now;
      fill(slot);
    });
    if (queued) {
      session->queued.fetch_add(1, std::memory_order_relaxed);
      totals.queued.fetch_add(1, std::memory_order_relaxed);
    } else {
      count(&SessionTraffic::dropped, *session);
    }
    return queued;
  }
};

std::unique_ptr<DdsBridge> DdsBridge::create(const DdsOptions& options) {
  if (options.domain < 0 || options.domain > 232) {
    throw rangeError("domain", "DDS: domain " + std::to_string(options.domain) + " is out of range (0..232)");
  }
  if (options.queue_capacity == 0) throw rangeError("queue_capacity", "DDS: queue_capacity must be > 0");
  auto impl = std::make_unique<Impl>(options.queue_capacity);

  const auto participant_qos = participantQos(options.profile_file, "amsim", impl->note);
  impl->participant =
      Participant::create(static_cast<fdds::DomainId_t>(options.domain), participant_qos);
  if (!impl->participant) {
    throw entityUnavailable("a participant on domain " + std::to_string(options.domain));
  }
  impl->publisher = impl->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  if (impl->publisher == nullptr) throw entityUnavailable("the publisher");

  namespace ros2 = amsim::msg::dds_;
  const bool want_v1 = options.topics != TopicVersions::kV2;
  const bool want_v2 = options.topics != TopicVersions::kV1;
  impl->v2_enabled = want_v2;
  const Impl::TopicSetSpec v1{kStateTopic,          kTorqueTopic,         nullptr,
                              kControlRequestTopic, kControlCommandTopic, kControlHistoryDepth};
  const Impl::TopicSetSpec v1_mirror{kRos2StateTopic,          kRos2TorqueTopic,         nullptr,
                                     kRos2ControlRequestTopic, kRos2ControlCommandTopic, kRos2ControlHistoryDepth};
  const Impl::TopicSetSpec v2{kV2StateTopic,          kV2TorqueTopic,         kV2VehicleTopic,
                              kV2ControlRequestTopic, kV2ControlCommandTopic, kControlHistoryDepth};
  const Impl::TopicSetSpec v2_mirror{kRos2V2StateTopic,          kRos2V2TorqueTopic,         kRos2V2VehicleTopic,
                                     kRos2V2ControlRequestTopic, kRos2V2ControlCommandTopic, kRos2ControlHistoryDepth};
  // amsim/session is not versioned: always there, whichever topics were asked for.
  impl->session_writer = impl->makeWriter(fdds::TypeSupport(new amsim::SessionEventPubSubType()), kSessionTopic,
                                          kSessionWriterProfile, sessionWriterQos());
  if (options.ros2_mirror)
    impl->ros2_session_writer = impl->makeWriter(fdds::TypeSupport(new ros2::SessionEvent_PubSubType()),
                                                 kRos2SessionTopic, kSessionWriterProfile, sessionWriterQos());
  if (want_v1) {
    impl->createSampleTopics(impl->v1, v1, fdds::TypeSupport(new amsim::StateSamplePubSubType()),
                             fdds::TypeSupport(new amsim::TorqueSamplePubSubType()));
    if (options.ros2_mirror)
      impl->createSampleTopics(impl->v1_ros2, v1_mirror, fdds::TypeSupport(new ros2::StateSample_PubSubType()),
                               fdds::TypeSupport(new ros2::TorqueSample_PubSubType()));
  }
  if (want_v2) {
    impl->createSampleTopics(impl->v2, v2, fdds::TypeSupport(new amsim::v2::StateSamplePubSubType()),
                             fdds::TypeSupport(new amsim::v2::TorqueSamplePubSubType()),
                             fdds::TypeSupport(new amsim::v2::VehiclePubSubType()));
    if (options.ros2_mirror)
      impl->createSampleTopics(impl->v2_ros2, v2_mirror, fdds::TypeSupport(new ros2::StateSampleV2_PubSubType()),
                               fdds::TypeSupport(new ros2::TorqueSampleV2_PubSubType()),
                               fdds::TypeSupport(new ros2::VehicleV2_PubSubType()));
  }
  // External control: requests written, commands read (docs/external-control.md).
  impl->subscriber = impl->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (impl->subscriber == nullptr) throw entityUnavailable("the subscriber");
  if (want_v1) {
    impl->createControlTopics(impl->v1, v1, fdds::TypeSupport(new amsim::ControlRequestPubSubType()),
                              fdds::TypeSupport(new amsim::ControlCommandPubSubType()), &impl->command_listener);
    if (options.ros2_mirror)
      impl->createControlTopics(impl->v1_ros2, v1_mirror, fdds::TypeSupport(new ros2::ControlRequest_PubSubType()),
                                fdds::TypeSupport(new ros2::ControlCommand_PubSubType()),
                                &impl->ros2_command_listener);
  }
  if (want_v2) {
    impl->createControlTopics(impl->v2, v2, fdds::TypeSupport(new amsim::v2::ControlRequestPubSubType()),
                              fdds::TypeSupport(new amsim::v2::ControlCommandPubSubType()),
                              &impl->v2_command_listener);
    if (options.ros2_mirror)
      impl->createControlTopics(impl->v2_ros2, v2_mirror,
                                fdds::TypeSupport(new ros2::ControlRequestV2_PubSubType()),
                                fdds::TypeSupport(new ros2::ControlCommandV2_PubSubType()),
                                &impl->v2_ros2_command_listener);
  }
  Impl* raw = impl.get();
  impl->writer_thread = std::thread([raw] {
    sys::nameCurrentThread("amsim-dds");
    sys::lowerCurrentThreadPriority();  // gives way to the simulation workers
    raw->writerLoop();
  });
  impl->notifier_thread = std::thread([raw] { raw->notifierLoop(); });
  return std::unique_ptr<DdsBridge>(new DdsBridge(std::move(impl)));
}

DdsBridge::DdsBridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

DdsBridge::~DdsBridge() = default;

DdsBridge::SessionRef DdsBridge::openSession(const std::string& session_id, VehicleDescription vehicle) const {
  if (!vehicle.empty()) validateVehicle(vehicle);
  return std::make_shared<SessionTraffic>(session_id, std::move(vehicle));
}

bool DdsBridge::publishSample(const SessionRef& session, std::uint64_t seq, const sim::Sample& s) {
  // The first sample says how many coordinates the session has: its description is queued
  // (never dropped, whether or not anyone reads the samples: the vehicle is transient-local)
  // when there is something to do with it (a vehicle to write, or a note that the session
  // is not on v1).
  if (!session->described.load(std::memory_order_relaxed) && !session->described.exchange(true)) {
    const auto coordinates = static_cast<std::uint64_t>(s.xi.size());
    if (impl_->v2_enabled || coordinates != kV1Coordinates)
      impl_->enqueueReserved(QueuedItem::Kind::Describe, session, coordinates);
  }
  if (!impl_->anySampleReader()) {
    impl_->count(&SessionTraffic::unmatched, *session, 2);  // one per sample topic
    return true;
  }
  return impl_->enqueue(session, [&](QueuedItem& slot) {
    slot.kind = QueuedItem::Kind::Sample;
    slot.seq = seq;
    slot.sample = s;
  });
}

bool DdsBridge::publishEvent(const SessionRef& session, const SessionEventInfo& event) {
  return impl_->enqueue(session, [&](QueuedItem& slot) {
    slot.kind = QueuedItem::Kind::Event;
    slot.seq = event.seq;
    slot.event = event;
  });
}

void DdsBridge::endSession(const SessionRef& session) { impl_->enqueueReserved(QueuedItem::Kind::Retire, session); }

void DdsBridge::forgetSession(const SessionRef& session) {
  impl_->enqueueReserved(QueuedItem::Kind::Forget, session);
}

bool DdsBridge::publishControlRequest(const std::string& session_id, std::uint64_t seq, double t,
                                      double Ts, const control::ControlInput& in) {
  // One sample per thread, reused: its string (and a v2 sample's sequences, reserved at
  // their bounds) keeps its capacity, so a write allocates nothing.
  bool ok = true, written = false;
  auto put = [&](fdds::DataWriter* writer, void* data) {
    written = true;
    ok = writer->write(data) && ok;
  };
  // Version 1 carries 8 coordinates only (the same rule as the samples).
  const bool on_v1 = in.xi.size() == static_cast<Eigen::Index>(kV1Coordinates);
  if (on_v1 && impl_->v1.request_writer != nullptr) {
    thread_local amsim::ControlRequest request;
    fillControlRequest(request, session_id, seq, t, Ts, in);
    put(impl_->v1.request_writer, &request);
  }
  if (on_v1 && impl_->v1_ros2.request_writer != nullptr) {
    thread_local amsim::msg::dds_::ControlRequest_ ros2_request;
    fillControlRequest(ros2_request, session_id, seq, t, Ts, in);
    put(impl_->v1_ros2.request_writer, &ros2_request);
  }
  if (impl_->v2.request_writer != nullptr) {
    thread_local amsim::v2::ControlRequest v2_request = [] {
      amsim::v2::ControlRequest r;
      reserveControlRequestV2(r);
      return r;
    }();
    fillControlRequestV2(v2_request, session_id, seq, t, Ts, in);
    put(impl_->v2.request_writer, &v2_request);
  }
  if (impl_->v2_ros2.request_writer != nullptr) {
    thread_local amsim::msg::dds_::ControlRequestV2_ v2_ros2_request = [] {
      amsim::msg::dds_::ControlRequestV2_ r;
      reserveControlRequestV2(r);
      return r;
    }();
    fillControlRequestV2(v2_ros2_request, session_id, seq, t, Ts, in);
    put(impl_->v2_ros2.request_writer, &v2_ros2_request);
  }
  return written && ok;
}

bool DdsBridge::controllerMatched() const { return impl_->controller_matched.load(); }

void DdsBridge::setControlHandler(ControlHandler handler) {
  std::unique_lock lock(impl_->handler_mutex);
  impl_->handler = std::move(handler);
}

std::optional<TopicVersions> parseTopicVersions(std::string_view text) {
  if (text == "v1") return TopicVersions::kV1;
  if (text == "v2") return TopicVersions::kV2;
  if (text == "both") return TopicVersions::kBoth;
  return std::nullopt;
}

const char* topicVersionsName(TopicVersions versions) {
  switch (versions) {
    case TopicVersions::kV1: return "v1";
    case TopicVersions::kV2: return "v2";
    case TopicVersions::kBoth: break;
  }
  return "both";
}

namespace {
DdsBridge::Counters read(const DdsBridge::SessionTraffic& t) {
  DdsBridge::Counters c;
  // handled before queued: queued only grows, so pending never reads below its true value.
  const std::uint64_t handled = t.handled.load(std::memory_order_acquire);
  c.pending = t.queued.load(std::memory_order_relaxed) - handled;
  c.state = t.state.load(std::memory_order_relaxed);
  c.torque = t.torque.load(std::memory_order_relaxed);
  c.events = t.events.load(std::memory_order_relaxed);
  c.dropped = t.dropped.load(std::memory_order_relaxed);
  c.unmatched = t.unmatched.load(std::memory_order_relaxed);
  return c;
}
}  // namespace

DdsBridge::Counters DdsBridge::counters(const SessionTraffic& session) { return read(session); }

DdsBridge::Counters DdsBridge::totals() const { return read(impl_->totals); }

int DdsBridge::matchedReaders(const std::string& topic) const {
  for (fdds::DataWriter* writer : impl_->writers()) {
    if (writer->get_topic()->get_name() != topic) continue;
    fdds::PublicationMatchedStatus status;
    writer->get_publication_matched_status(status);
    return status.current_count;
  }
  return 0;
}

bool DdsBridge::flush(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!impl_->queue.waitHandled(timeout)) return false;
  for (fdds::DataWriter* writer : impl_->writers()) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::steady_clock::duration::zero()) return false;
    const auto wait = toDdsDuration(left);
    if (writer->wait_for_acknowledgments(wait) != ReturnCode_t::RETCODE_OK) {
      std::fprintf(stderr, "DDS: flush: %s not acknowledged\n", writer->get_topic()->get_name().c_str());
      return false;
    }
  }
  return true;
}

const std::string& DdsBridge::note() const { return impl_->note; }

}  // namespace amsim::dds
