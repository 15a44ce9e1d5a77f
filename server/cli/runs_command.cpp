#include "server/cli/runs_command.hpp"

#include "server/archive/sqlite_archive.hpp"
#include "server/io/json_text.hpp"
#include "server/io/mcap_export.hpp"
#include "server/engine/sample_query.hpp"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>

namespace amsim::cli {

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitNotFound = 4;

using nlohmann::json;

struct RunsOptions {
  std::string data_dir = "data";
  bool json_output = false;
  std::vector<std::string> ids;
  std::string format = "csv";
  std::string output;
  double from = -std::numeric_limits<double>::infinity();
  double to = std::numeric_limits<double>::infinity();
  std::uint64_t every = 1;
};

[[noreturn]] void fail(const std::string& message, int code = kExitBadInput) {
  std::cerr << "amsim runs: " << message << "\n";
  throw CLI::RuntimeError(code);
}

std::unique_ptr<archive::SqliteArchive> openArchive(const RunsOptions& o, archive::OpenMode mode) {
  try {
    archive::ArchiveOptions a;
    a.dir = o.data_dir;
    a.mode = mode;
    return std::make_unique<archive::SqliteArchive>(a);
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

std::string timeText(double unix_seconds) {
  const std::time_t t = static_cast<std::time_t>(unix_seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string cell(const json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return "-";
  if (j[key].is_string()) return j[key].get<std::string>();
  return io::toText(j[key]);
}

void list(const RunsOptions& o) {
  auto store = openArchive(o, archive::OpenMode::kReadOnly);
  const auto runs = store->briefs();
  if (o.json_output) {
    std::cout << io::toText(json{{"runs", runs}, {"server_running", store->serverRunning()}}) << "\n";
    return;
  }
  std::printf("%-16s %-12s %-8s %-16s %10s %10s  %s\n", "ID", "STATE", "CTRL", "SCENARIO", "T [s]", "STEPS", "CREATED (UTC)");
  for (const auto& r : runs) {
    std::printf("%-16s %-12s %-8s %-16s %10.4f %10s  %s\n", cell(r, "id").c_str(), cell(r, "state").c_str(),
                cell(r, "controller").c_str(), cell(r, "scenario_name").c_str(), r.value("t", 0.0),
                cell(r, "steps").c_str(), timeText(r.value("created_at", 0.0)).c_str());
  }
  std::printf("%zu run(s) in %s%s\n", runs.size(), o.data_dir.c_str(),
              store->serverRunning() ? " (a server is using it)" : "");
}

void show(const RunsOptions& o) {
  auto store = openArchive(o, archive::OpenMode::kReadOnly);
  const auto run = store->describe(o.ids.front());
  if (!run) fail("no run with id '" + o.ids.front() + "' in " + o.data_dir, kExitNotFound);
  json out = *run;
  out["command_log"] = store->commands(o.ids.front()).value_or(json::array());
  std::cout << out.dump(2, ' ', false, json::error_handler_t::replace) << "\n";
}

void exportRun(const RunsOptions& o) {
  if (o.format != "csv" && o.format != "json" && o.format != "mcap")
    fail("--format must be csv, json or mcap, got '" + o.format + "'");
  auto store = openArchive(o, archive::OpenMode::kReadOnly);
  const std::string& id = o.ids.front();
  auto run = store->describe(id);
  if (!run) fail("no run with id '" + id + "' in " + o.data_dir, kExitNotFound);
  engine::SampleQuery q;
  q.from = o.from;
  q.to = o.to;
  q.every = o.every;
  q.full_archive = true;  // an export is everything archived, at archive_hz
  io::SampleSet set = *store->samples(id, q);
  if (run->contains("scenario")) io::nameColumns(set, (*run)["scenario"]);  // a URDF vehicle's joint columns
  std::string body;
  if (o.format == "csv") {
    body = io::sampleSetToCsv(set);
  } else if (o.format == "mcap") {
    // The channels a Foxglove client of the live run sees, for Foxglove or Lichtblick.
    body = io::runToMcap(*run, store->commands(id).value_or(json::array()), set);
  } else {
    // The JSON export is the whole record: description, command log and samples.
    const json whole =
        io::runExportDocument(*run, store->commands(id).value_or(json::array()), io::sampleSetToJson(id, set));
    body = io::toText(whole) + "\n";
  }
  if (o.output.empty() || o.output == "-") {
    std::cout << body;
    return;
  }
  std::ofstream file(o.output, std::ios::binary);
  file << body;
  file.close();
  if (!file) fail("cannot write " + o.output);
  std::cerr << "amsim runs: wrote " << o.output << "\n";
}

void remove(const RunsOptions& o) {
  auto store = openArchive(o, archive::OpenMode::kMaintain);
  int missing = 0;
  for (const auto& id : o.ids) {
    const auto run = store->describe(id);
    if (!run) {
      std::cerr << "amsim runs: no run with id '" << id << "'\n";
      ++missing;
      continue;
    }
    const std::string state = run->value("state", "");
    if (store->serverRunning() && (state == "running" || state == "paused"))
      fail("run " + id + " is live on the server using " + o.data_dir + "; stop it (or DELETE it over HTTP) first");
    store->remove(id);
    std::cout << "deleted " << id << "\n";
  }
  if (missing > 0) throw CLI::RuntimeError(kExitNotFound);
}

}  // namespace

void addRunsCommand(CLI::App& app) {
  auto o = std::make_shared<RunsOptions>();
  CLI::App* runs = app.add_subcommand("runs", "read the run archive of `amsim serve` (list, show, export, delete)");
  runs->require_subcommand(1);
  runs->add_option("--data-dir", o->data_dir, "the server's data directory")->capture_default_str();

  CLI::App* ls = runs->add_subcommand("list", "list archived runs, oldest first");
  ls->add_flag("--json", o->json_output, "print JSON instead of a table");
  ls->callback([o] { list(*o); });

  CLI::App* sh = runs->add_subcommand("show", "print one run's description and command log as JSON");
  sh->add_option("id", o->ids, "run id")->required()->expected(1);
  sh->callback([o] { show(*o); });

  CLI::App* ex = runs->add_subcommand("export", "write one run's samples as CSV (header with units), the whole run as JSON, or as an MCAP file");
  ex->add_option("id", o->ids, "run id")->required()->expected(1);
  ex->add_option("--format", o->format, "csv, json or mcap (Foxglove/Lichtblick)")->capture_default_str();
  ex->add_option("--output,-o", o->output, "file to write (default: standard output)");
  ex->add_option("--from", o->from, "first sample time [s]");
  ex->add_option("--to", o->to, "last sample time [s]");
  ex->add_option("--every", o->every, "every Nth sample")->check(CLI::PositiveNumber);
  ex->callback([o] { exportRun(*o); });

  CLI::App* del = runs->add_subcommand("delete", "delete runs and their samples");
  del->add_option("ids", o->ids, "run ids")->required();
  del->callback([o] { remove(*o); });

  // --data-dir may also follow the action (amsim runs list --data-dir D).
  for (CLI::App* sub : {ls, sh, ex, del})
    sub->add_option("--data-dir", o->data_dir, "the server's data directory");
}

}  // namespace amsim::cli
