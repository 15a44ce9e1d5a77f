#include "server/dds/dds_bridge.hpp"
#include "server/dds/dds_error.hpp"

#include "server/dds/convert.hpp"
#include "server/dds/endpoints.hpp"
#include "server/dds/participant.hpp"
#include "server/dds/qos.hpp"
#include "server/dds/sample_queue.hpp"
#include "server/dds/topics.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/thread_priority.hpp"
#include "sim/core/error.hpp"

#include "amsim_idl/amsimPubSubTypes.h"
#include "amsim_idl/amsim_ros2PubSubTypes.h"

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

  // One set of the bridge's endpoints, by role: the native topics, or their ROS 2 mirrors
  // (the same roles under "rt/" names, in ROS 2's types). A set that was not created has
  // null endpoints.
  struct TopicSet {
    fdds::DataWriter* state_writer = nullptr;
    fdds::DataWriter* torque_writer = nullptr;
    fdds::DataWriter* session_writer = nullptr;
    fdds::DataWriter* request_writer = nullptr;
    fdds::DataReader* command_reader = nullptr;
    SampleReadersListener state_readers, torque_readers;
    bool anySampleReaders() const { return state_readers.any() || torque_readers.any(); }
  };
  // What tells the two sets apart: their topic names and their control topics' history.
  struct TopicSetSpec {
    const char* state_topic;
    const char* torque_topic;
    const char* session_topic;
    const char* request_topic;
    const char* command_topic;
    int control_depth;  // per-instance history of the control topics
  };

  // Owns the publisher, the writers and the topics below (deleted with the participant).
  Participant participant;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  TopicSet native, ros2;
  RequestReadersListener request_listener;
  CommandListener<amsim::ControlCommand> command_listener;
  CommandListener<amsim::msg::dds_::ControlCommand_> ros2_command_listener;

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
  std::vector<std::pair<QueuedItem::Kind, SessionRef>> pending_ends;

  // Reused by the writer thread only.
  amsim::StateSample state;
  amsim::TorqueSample torque;
  amsim::SessionEvent event;
  amsim::msg::dds_::StateSample_ ros2_state;
  amsim::msg::dds_::TorqueSample_ ros2_torque;
  amsim::msg::dds_::SessionEvent_ ros2_event;

  explicit Impl(std::size_t capacity) : queue(capacity, kReservedSlots) {
    request_listener.impl = this;
    command_listener.impl = this;
    ros2_command_listener.impl = this;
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
    for (fdds::DataWriter* writer : {native.request_writer, ros2.request_writer}) {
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
    for (fdds::DataWriter* w : {native.state_writer, native.torque_writer, native.session_writer,
                                ros2.state_writer, ros2.torque_writer, ros2.session_writer,
                                native.request_writer, ros2.request_writer}) {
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

  // A set's sample and session writers (on the publisher); the sample writers count their
  // readers, so that nothing is written to a topic nobody reads.
  void createSampleTopics(TopicSet& set, const TopicSetSpec& spec, fdds::TypeSupport state_type,
                          fdds::TypeSupport torque_type, fdds::TypeSupport session_type) {
    set.state_writer = makeWriter(state_type, spec.state_topic, kStateWriterProfile, sampleWriterQos(), &set.state_readers);
    set.torque_writer =
        makeWriter(torque_type, spec.torque_topic, kTorqueWriterProfile, sampleWriterQos(), &set.torque_readers);
    set.session_writer = makeWriter(session_type, spec.session_topic, kSessionWriterProfile, sessionWriterQos());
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
    return native.anySampleReaders() || ros2.anySampleReaders();
  }

  // Adds to one of a session's counts and to the same total.
  void count(std::atomic<std::uint64_t> SessionTraffic::*counter, SessionTraffic& session,
             std::uint64_t n = 1) {
    (session.*counter).fetch_add(n, std::memory_order_relaxed);
    (totals.*counter).fetch_add(n, std::memory_order_relaxed);
  }

  void writeSample(const QueuedItem& item) {
    SessionTraffic& session = *item.session;
    const std::string& id = session.session_id;
    const auto stamp = toDdsTime(item.enqueued_ns);
    if (!native.state_readers.any()) {
      count(&SessionTraffic::unmatched, session);
    } else {
      fillState(state, id, item.seq, item.sample);
      count(write(native.state_writer, &state, stamp) ? &SessionTraffic::state : &SessionTraffic::dropped, session);
    }
    if (!native.torque_readers.any()) {
      count(&SessionTraffic::unmatched, session);
    } else {
      fillTorque(torque, id, item.seq, item.sample);
      count(write(native.torque_writer, &torque, stamp) ? &SessionTraffic::torque : &SessionTraffic::dropped, session);
    }
    if (ros2.state_writer != nullptr && ros2.state_readers.any()) {
      fillState(ros2_state, id, item.seq, item.sample);
      write(ros2.state_writer, &ros2_state, stamp);
    }
    if (ros2.torque_writer != nullptr && ros2.torque_readers.any()) {
      fillTorque(ros2_torque, id, item.seq, item.sample);
      write(ros2.torque_writer, &ros2_torque, stamp);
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
    count(write(native.session_writer, &event, stamp) ? &SessionTraffic::events : &SessionTraffic::dropped,
          *item.session);
    if (ros2.session_writer != nullptr) {
      fillEvent(ros2_event, item);
      write(ros2.session_writer, &ros2_event, stamp);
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
        } else if (item.kind == QueuedItem::Kind::Retire) {
          retireSession(item.session->session_id);
        } else if (item.kind == QueuedItem::Kind::Forget) {
          forgetSession(item.session->session_id);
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
      std::vector<std::pair<QueuedItem::Kind, SessionRef>> overflow;
      {
        std::lock_guard lock(pending_mutex);
        overflow.swap(pending_ends);
      }
      for (const auto& [kind, session] : overflow) {
        if (kind == QueuedItem::Kind::Retire) retireSession(session->session_id);
        else forgetSession(session->session_id);
        session->handled.fetch_add(1, std::memory_order_release);
        totals.handled.fetch_add(1, std::memory_order_relaxed);
      }
      queue.markHandled(n);
    }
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
    retireInstance<amsim::StateSample>(native.state_writer, session_id);
    retireInstance<amsim::TorqueSample>(native.torque_writer, session_id);
    retireInstance<amsim::ControlRequest>(native.request_writer, session_id);
  }

  // A session dropped from the server: its last events go too. Only unregistered, not
  // disposed: Fast DDS 2.9 names the instance of either by its key hash alone, an MD5 for a
  // string key that Cyclone DDS cannot map back, and a Cyclone reader of this transient-
  // local topic that joins later is then handed the unregistration and stalls on it.
  void forgetSession(const std::string& session_id) {
    amsim::SessionEvent key;
    key.session_id(session_id);
    native.session_writer->unregister_instance(&key, fdds::HANDLE_NIL);
  }

  bool pastDiscardDeadline() const {
    const std::int64_t after = discard_after_ns.load(std::memory_order_relaxed);
    return after != 0 && std::chrono::steady_clock::now().time_since_epoch().count() > after;
  }

  // Queues the end of a session (Retire or Forget) in the reserved slots; never lost.
  void enqueueEnd(QueuedItem::Kind kind, const SessionRef& session) {
    // Counted as queued first, so `pending` never reads 0 while the end is on its way.
    session->queued.fetch_add(1, std::memory_order_relaxed);
    totals.queued.fetch_add(1, std::memory_order_relaxed);
    const bool queued = queue.push(
        [&](QueuedItem& slot) {
          slot.kind = kind;
          slot.session = session;
        },
        /*reserved=*/true);
    if (!queued) {
      std::lock_guard lock(pending_mutex);
      pending_ends.emplace_back(kind, session);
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
  const Impl::TopicSetSpec native{kStateTopic,          kTorqueTopic,          kSessionTopic,
                                  kControlRequestTopic, kControlCommandTopic,  kControlHistoryDepth};
  const Impl::TopicSetSpec mirror{kRos2StateTopic,          kRos2TorqueTopic,         kRos2SessionTopic,
                                  kRos2ControlRequestTopic, kRos2ControlCommandTopic, kRos2ControlHistoryDepth};
  impl->createSampleTopics(impl->native, native, fdds::TypeSupport(new amsim::StateSamplePubSubType()),
                           fdds::TypeSupport(new amsim::TorqueSamplePubSubType()),
                           fdds::TypeSupport(new amsim::SessionEventPubSubType()));
  if (options.ros2_mirror)
    impl->createSampleTopics(impl->ros2, mirror, fdds::TypeSupport(new ros2::StateSample_PubSubType()),
                             fdds::TypeSupport(new ros2::TorqueSample_PubSubType()),
                             fdds::TypeSupport(new ros2::SessionEvent_PubSubType()));
  // External control: requests written, commands read (docs/external-control.md).
  impl->subscriber = impl->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (impl->subscriber == nullptr) throw entityUnavailable("the subscriber");
  impl->createControlTopics(impl->native, native, fdds::TypeSupport(new amsim::ControlRequestPubSubType()),
                            fdds::TypeSupport(new amsim::ControlCommandPubSubType()), &impl->command_listener);
  if (options.ros2_mirror)
    impl->createControlTopics(impl->ros2, mirror, fdds::TypeSupport(new ros2::ControlRequest_PubSubType()),
                              fdds::TypeSupport(new ros2::ControlCommand_PubSubType()),
                              &impl->ros2_command_listener);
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

DdsBridge::SessionRef DdsBridge::openSession(const std::string& session_id) const {
  return std::make_shared<SessionTraffic>(session_id);
}

bool DdsBridge::publishSample(const SessionRef& session, std::uint64_t seq, const sim::Sample& s) {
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

void DdsBridge::endSession(const SessionRef& session) { impl_->enqueueEnd(QueuedItem::Kind::Retire, session); }

void DdsBridge::forgetSession(const SessionRef& session) { impl_->enqueueEnd(QueuedItem::Kind::Forget, session); }

bool DdsBridge::publishControlRequest(const std::string& session_id, std::uint64_t seq, double t,
                                      double Ts, const control::ControlInput& in) {
  // One sample per thread, reused: its string keeps its capacity, so a write allocates nothing.
  thread_local amsim::ControlRequest request;
  fillControlRequest(request, session_id, seq, t, Ts, in);
  bool ok = impl_->native.request_writer->write(&request);
  if (impl_->ros2.request_writer != nullptr) {
    thread_local amsim::msg::dds_::ControlRequest_ ros2_request;
    fillControlRequest(ros2_request, session_id, seq, t, Ts, in);
    ok = impl_->ros2.request_writer->write(&ros2_request) && ok;
  }
  return ok;
}

bool DdsBridge::controllerMatched() const { return impl_->controller_matched.load(); }

void DdsBridge::setControlHandler(ControlHandler handler) {
  std::unique_lock lock(impl_->handler_mutex);
  impl_->handler = std::move(handler);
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
