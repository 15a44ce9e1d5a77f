#include "server/net/metrics_text.hpp"

#include <charconv>
#include <cmath>

namespace amsim::net {

using nlohmann::json;

namespace {

class MetricsWriter {
 public:
  void family(const char* name, const char* type, const char* help) {
    out_ += "# HELP ";
    out_ += name;
    out_ += ' ';
    out_ += help;
    out_ += "\n# TYPE ";
    out_ += name;
    out_ += ' ';
    out_ += type;
    out_ += '\n';
  }
  // A family of one unlabelled sample.
  void single(const char* name, const char* type, const char* help, double value) {
    family(name, type, help);
    sample(name, value);
  }
  void sample(const std::string& name, double value, const std::string& labels = "") {
    out_ += name;
    if (!labels.empty()) out_ += "{" + labels + "}";
    out_ += ' ';
    appendValue(value);
    out_ += '\n';
  }
  // A histogram from log-bucketed seconds, at power-of-two microsecond edges (exact for
  // LatenessHistogram's buckets).
  void histogram(const char* name, const char* help, const engine::LatenessHistogram& h) {
    family(name, "histogram", help);
    const std::string base = name;
    for (int k = 0; k <= 22; k += 2) {  // 1 us ... about 4 s
      const double edge = std::ldexp(1e-6, k);
      sample(base + "_bucket", static_cast<double>(h.countAtOrBelow(edge)), "le=\"" + number(edge) + "\"");
    }
    sample(base + "_bucket", static_cast<double>(h.count()), "le=\"+Inf\"");
    sample(base + "_sum", h.sum());
    sample(base + "_count", static_cast<double>(h.count()));
  }
  std::string take() { return std::move(out_); }

  static std::string number(double v) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
  }

 private:
  void appendValue(double v) { out_ += number(v); }
  std::string out_;
};

double num(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return 0.0;
  return j[key].get<double>();
}

}  // namespace

std::string prometheusMetrics(const engine::SessionManager& sessions) {
  const json stats = sessions.stats();
  MetricsWriter w;

  w.family("amsim_sessions", "gauge", "Sessions held in memory by state.");
  for (const auto& [state, n] : stats["sessions"]["by_state"].items())
    w.sample("amsim_sessions", n.get<double>(), "state=\"" + state + "\"");

  w.single("amsim_steps_total", "counter", "Integration steps taken by all sessions.", num(stats, "steps_total"));
  w.single("amsim_steps_per_second", "gauge", "Integration steps per wall second over the last interval.", num(stats, "steps_per_second"));
  w.single("amsim_workers", "gauge", "Simulation worker threads.", num(stats, "workers"));

  w.histogram("amsim_lateness_seconds",
              "Real-time lateness per batch: how long after its wall-clock due time a batch's step was computed.",
              sessions.lateness());

  w.single("amsim_websocket_clients", "gauge", "Open WebSocket connections.", num(stats, "clients"));
  w.single("amsim_subscriptions", "gauge", "Telemetry subscriptions of sessions in memory.", num(stats, "subscriptions"));
  w.single("amsim_frames_sent_total", "counter", "Telemetry frames written to WebSocket clients.", num(stats, "frames_sent"));
  w.single("amsim_frames_dropped_total", "counter", "Telemetry frames dropped for slow WebSocket clients.", num(stats, "frames_dropped"));
  w.single("amsim_events_sent_total", "counter", "Event frames written to WebSocket clients.", num(stats, "events_sent"));

  const json& link = stats["controller_link"];
  w.single("amsim_controller_link_sessions", "gauge", "External-controller sessions in memory.", num(link, "sessions"));
  w.single("amsim_controller_link_connected", "gauge", "External-controller sessions with a controller connected.", num(link, "connected"));
  w.single("amsim_controller_link_waiting", "gauge", "Lockstep sessions waiting for their command.", num(link, "waiting"));
  w.family("amsim_controller_link_total", "counter", "External-control requests, commands and their failures (sessions in memory).");
  for (const char* key : {"requests", "commands", "late", "ignored", "rejected", "timeouts"})
    w.sample("amsim_controller_link_total", num(link, key), std::string("kind=\"") + key + "\"");
  w.histogram("amsim_controller_round_trip_seconds",
              "External-control round trip: request published to command applied.", sessions.controlRoundTrip());

  const json& dds = stats["dds"];
  w.family("amsim_dds_samples_total", "counter", "Samples written on DDS topics.");
  for (const char* topic : {"state", "torque"})
    w.sample("amsim_dds_samples_total", num(dds, topic), std::string("topic=\"") + topic + "\"");
  w.single("amsim_dds_events_total", "counter", "Session events written on amsim/session.", num(dds, "events"));
  w.single("amsim_dds_dropped_total", "counter", "Samples the DDS bridge dropped (its queue was full).", num(dds, "dropped"));
  w.single("amsim_dds_enabled", "gauge", "1 when the server publishes on DDS.", dds.is_null() ? 0.0 : 1.0);

  const json& studies = stats["studies"];
  w.single("amsim_studies_running", "gauge", "Studies computing runs.", num(studies, "running"));
  w.single("amsim_study_runs_total", "counter", "Study runs computed by this process.", num(studies, "runs_done"));

  const json& archive = stats["archive"];
  w.single("amsim_archive_enabled", "gauge", "1 when the server records runs in its archive.", archive.is_null() ? 0.0 : 1.0);
  if (!archive.is_null()) {
    w.single("amsim_archive_queue_samples", "gauge", "Samples waiting to be written to the archive.", num(archive, "queue_samples"));
    w.single("amsim_archive_queue_records", "gauge", "Records (samples chunks, commands, states) waiting to be written.", num(archive, "queue_records"));
    w.single("amsim_archive_samples_written_total", "counter", "Samples written to the archive.", num(archive, "samples_written"));
    w.single("amsim_archive_samples_dropped_total", "counter", "Samples the archive dropped (queue full or write failed).", num(archive, "samples_dropped"));
    w.single("amsim_archive_write_errors_total", "counter", "Archive transactions that failed.", num(archive, "errors"));
    w.single("amsim_archive_runs", "gauge", "Runs in the archive.", num(archive, "runs"));
    w.single("amsim_archive_bytes", "gauge", "Size of the archive database file.", num(archive, "bytes"));
    w.single("amsim_archive_retention_deleted_total", "counter", "Runs deleted by the archive's size limit.", num(archive, "retention_deleted"));
    if (const auto* store = sessions.archive())
      w.histogram("amsim_archive_write_seconds", "Time to write one batch (transaction) to the archive.",
                  store->writeLatency());
  }
  return w.take();
}

}  // namespace amsim::net
