// The study front end: reads the spec, runs the shard's missing runs on worker threads,
// journals each finished row as it lands (so a killed study resumes where it stopped), and
// writes results.csv, summary.json and spec.json; `merge` joins shard folders.
#include "server/cli/study_command.hpp"

#include "server/cli/progress.hpp"
#include "server/io/scenario_json.hpp"
#include "server/study/study_spec.hpp"
#include "server/study/study_table.hpp"

#include <fcntl.h>
#include <sched.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

namespace amsim::cli {

namespace {

namespace fs = std::filesystem;
using study::Json;
using study::StudySpec;

constexpr int kExitBadInput = 2;
constexpr const char* kJournal = "runs.journal";

[[noreturn]] void fail(const std::string& command, const std::string& message) {
  std::cerr << "amsim " << command << ": " << message << "\n";
  throw CLI::RuntimeError(kExitBadInput);
}

Json readJsonFile(const std::string& command, const fs::path& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) fail(command, "cannot read " + what + " '" + path.string() + "'");
  try {
    return Json::parse(in);
  } catch (const Json::exception& e) {
    // JSON has no NaN or infinity: 1e999 is a number overflow, reported with its place.
    fail(command, what + " '" + path.string() + "' is not valid JSON: " + e.what());
  }
}

// A base scenario file's `model.urdf` (relative to that file) becomes `model.urdf_text`:
// the study's spec.json then holds the whole vehicle, so its runs, its shards and a Slurm
// array's workers read no other file.
void inlineUrdf(Json& scenario, const fs::path& scenario_file) {
  io::resolveScenarioPaths(scenario, scenario_file.parent_path().string());
  if (!scenario.is_object() || !scenario.contains("model") || !scenario["model"].is_object()) return;
  Json& model = scenario["model"];
  if (!model.contains("urdf") || !model["urdf"].is_string()) return;  // the scenario check names the problem
  const std::string urdf = model["urdf"].get<std::string>();
  std::ifstream in(urdf, std::ios::binary);
  if (!in)
    throw fieldError("base.model.urdf",
                     "the URDF file '" + urdf + "' (named by " + scenario_file.string() + ") cannot be read",
                     "invalid_value");
  std::ostringstream text;
  text << in.rdbuf();
  model.erase("urdf");
  model["urdf_text"] = text.str();
}

StudySpec parseSpec(const std::string& command, const Json& doc, const fs::path& relative_to) {
  try {
    return study::parseStudySpec(doc, [&](const std::string& name) {
      const fs::path file = fs::path(name).is_absolute() ? fs::path(name) : relative_to / name;
      std::ifstream in(file);
      if (!in) throw fieldError("base", "base '" + name + "' is neither a preset nor a readable file (" + file.string() + ")",
                                "invalid_value");
      Json loaded = Json::parse(in, nullptr, false);
      if (loaded.is_discarded()) throw fieldError("base", "the scenario file '" + file.string() + "' is not valid JSON",
                                                 "invalid_json");
      inlineUrdf(loaded, file);
      return loaded;
    });
  } catch (const Error& e) {
    fail(command, std::string("invalid study spec: ") + e.what() + (e.path().empty() ? "" : " [field " + e.path() + "]"));
  }
}

void writeFileAtomically(const std::string& command, const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) fail(command, "cannot write '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail(command, "cannot rename '" + tmp.string() + "' to '" + path.string() + "': " + ec.message());
}

std::string specText(const StudySpec& spec) { return spec.canonical.dump(2) + "\n"; }

// The complete rows of a results.csv or journal written for this spec, by index. The
// journal starts with the spec's hash line; results.csv with its header row (an older
// results.csv with the hash line before it is read too). Which study a results.csv belongs
// to is its folder's spec.json, checked by the caller.
enum class RowFile { kResults, kJournal };

void readRows(const StudySpec& spec, const fs::path& path, RowFile kind, std::map<std::uint64_t, study::ParsedRow>& rows,
              const std::string& command) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.empty()) return;  // nothing written yet
  const std::string hash_line = study::hashLine(spec);
  std::size_t begin = 0;
  if (text.rfind(hash_line, 0) == 0) {
    begin = hash_line.size();
  } else if (kind == RowFile::kJournal || text.rfind("# amsim study ", 0) == 0) {
    fail(command, "'" + path.string() + "' belongs to another study (its first line is not '" +
                      hash_line.substr(0, hash_line.size() - 1) + "')");
  }
  if (kind == RowFile::kResults) {
    const std::string header = study::resultsHeader(spec);
    if (text.compare(begin, header.size(), header) != 0)
      fail(command, "'" + path.string() + "' belongs to another study (its header row is not this spec's: '" +
                        header.substr(0, header.size() - 1) + "')");
    begin += header.size();
  }
  while (begin < text.size()) {
    const std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) break;  // a row cut off by a kill: run it again
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    if (auto row = study::parseRow(spec, line)) {
      const auto [it, inserted] = rows.emplace(row->index, *row);
      if (!inserted && it->second.text != row->text)
        fail(command, "run " + std::to_string(row->index) + " has two different rows ('" + path.string() + "')");
    }
  }
}

std::string renderResults(const StudySpec& spec, const std::map<std::uint64_t, study::ParsedRow>& rows) {
  std::string out = study::resultsHeader(spec);
  for (const auto& [index, row] : rows) out += row.text + "\n";
  return out;
}

// results.csv, summary.json and spec.json of `rows`; prints the summary table.
void writeOutputs(const std::string& command, const StudySpec& spec, const fs::path& dir,
                  const std::map<std::uint64_t, study::ParsedRow>& rows) {
  std::vector<study::ParsedRow> ordered;
  ordered.reserve(rows.size());
  for (const auto& [index, row] : rows) ordered.push_back(row);
  const Json summary = study::summarize(spec, ordered);
  writeFileAtomically(command, dir / "spec.json", specText(spec));
  writeFileAtomically(command, dir / "results.csv", renderResults(spec, rows));
  writeFileAtomically(command, dir / "summary.json", summary.dump(2) + "\n");
  std::cout << study::summaryTable(spec, summary);
}

struct Shard {
  std::uint64_t index = 0, count = 1;
};

Shard parseShard(const std::string& command, const std::string& text, const std::string& source) {
  const auto slash = text.find('/');
  Shard s;
  try {
    std::size_t used_i = 0, used_n = 0;
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    s.index = std::stoull(text.substr(0, slash), &used_i);
    s.count = std::stoull(text.substr(slash + 1), &used_n);
    if (used_i != slash || used_n != text.size() - slash - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(command, source + " '" + text + "' must look like I/N (e.g. 0/4)");
  }
  if (s.count == 0 || s.index >= s.count)
    fail(command, source + " '" + text + "': need N >= 1 and 0 <= I < N (Slurm arrays must start at 0)");
  return s;
}

unsigned defaultJobs() {
  // Inside a Slurm allocation, the CPUs it gave this node; else the CPUs this process may use.
  if (const char* slurm = std::getenv("SLURM_CPUS_ON_NODE")) {
    const int n = std::atoi(slurm);
    if (n > 0) return static_cast<unsigned>(n);
  }
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return static_cast<unsigned>(CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

// ------------------------------------------------------------------- study

struct StudyOptions {
  std::string spec_file;
  std::string out_dir;
  unsigned jobs = 0;
  std::string shard;
  bool count_only = false;
};

void studyCommand(const StudyOptions& o) {
  const std::string command = "study";
  if (o.spec_file.empty()) fail(command, "give a study spec file (amsim study spec.json) or use 'amsim study merge'");
  const fs::path spec_path(o.spec_file);
  const StudySpec spec = parseSpec(command, readJsonFile(command, spec_path, "study spec"), spec_path.parent_path());

  if (o.count_only) {
    std::cout << spec.runCount() << "\n";
    return;
  }
  Shard shard;
  if (!o.shard.empty()) {
    shard = parseShard(command, o.shard, "--shard");
  } else if (const char* id = std::getenv("SLURM_ARRAY_TASK_ID")) {
    const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
    if (!count) fail(command, "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; pass --shard I/N");
    shard = parseShard(command, std::string(id) + "/" + count, "SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT");
  }

  const fs::path dir = o.out_dir.empty() ? fs::path(spec_path.stem().string() + "-study") : fs::path(o.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) fail(command, "cannot create --out '" + dir.string() + "': " + ec.message());
  // One writer per folder: a second study (a Slurm task resubmitted while the first still
  // runs) would interleave its journal with the first one's.
  const int lock = ::open((dir / ".lock").c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX | LOCK_NB) != 0)
    fail(command, "another amsim study is writing to --out '" + dir.string() + "'");
  if (fs::exists(dir / "spec.json")) {
    const Json previous = readJsonFile(command, dir / "spec.json", "spec");
    if (previous != spec.canonical)
      fail(command, "--out '" + dir.string() + "' holds another study (its spec.json differs); choose another folder");
  } else if (fs::exists(dir / "results.csv") || fs::exists(dir / kJournal)) {
    // spec.json is the study's identity: rows without it could be any study's.
    fail(command, "--out '" + dir.string() + "' holds results without a spec.json (which study they belong to is unknown); "
                  "choose another folder or put that study's spec.json back");
  }
  writeFileAtomically(command, dir / "spec.json", specText(spec));

  // Resume: rows already in results.csv or in the journal of a killed run are kept.
  std::map<std::uint64_t, study::ParsedRow> rows;
  readRows(spec, dir / "results.csv", RowFile::kResults, rows, command);
  readRows(spec, dir / kJournal, RowFile::kJournal, rows, command);
  std::erase_if(rows, [&](const auto& entry) { return entry.first % shard.count != shard.index; });

  std::vector<std::uint64_t> pending;
  std::uint64_t in_shard = 0;
  for (std::uint64_t i = shard.index; i < spec.runCount(); i += shard.count) {
    ++in_shard;
    if (!rows.contains(i)) pending.push_back(i);
  }
  const unsigned jobs = static_cast<unsigned>(
      std::max<std::uint64_t>(1, std::min<std::uint64_t>(o.jobs ? o.jobs : defaultJobs(), pending.size())));
  std::cerr << "amsim study " << spec.hash << ": " << spec.runCount() << " runs";
  if (shard.count > 1) std::cerr << ", shard " << shard.index << "/" << shard.count << " has " << in_shard;
  std::cerr << "; " << rows.size() << " already done, " << pending.size() << " to run on " << jobs << " thread"
            << (jobs == 1 ? "" : "s") << "\n";

  // The journal restarts with the rows kept, so a line cut off by a kill never glues onto
  // the next row.
  const fs::path journal_path = dir / kJournal;
  {
    std::string text = study::hashLine(spec);
    for (const auto& [index, row] : rows) text += row.text + "\n";
    writeFileAtomically(command, journal_path, text);
  }
  const int journal = ::open(journal_path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (journal < 0) fail(command, "cannot open '" + journal_path.string() + "': " + std::strerror(errno));

  ProgressBar progress("study", pending.size(), static_cast<int>(jobs), "runs");
  std::mutex mutex;
  std::atomic<std::size_t> next{0};
  std::atomic<bool> write_failed{false};
  std::uint64_t invalid = 0;
  std::string first_invalid;
  auto worker = [&](int slot) {
    for (std::size_t k = next++; k < pending.size(); k = next++) {
      const std::uint64_t index = pending[k];
      sim::RunCallbacks callbacks;
      callbacks.on_progress = [&, slot](double f) { progress.update(slot, std::min(f, 1.0)); };
      const study::RunOutcome outcome = study::runStudyRun(spec, index, callbacks);
      const std::string text = study::resultRow(spec, study::runPoint(spec, index), outcome);
      auto row = study::parseRow(spec, text);
      const std::string line = text + "\n";
      std::lock_guard lock(mutex);
      if (::write(journal, line.data(), line.size()) != static_cast<ssize_t>(line.size())) write_failed = true;
      rows.emplace(index, std::move(*row));
      if (!outcome.result && invalid++ == 0) first_invalid = "run " + std::to_string(index) + ": " + outcome.invalid_reason;
      progress.complete(slot);
    }
  };
  {
    std::vector<std::jthread> threads;
    for (unsigned t = 0; t < jobs; ++t) threads.emplace_back(worker, static_cast<int>(t));
  }
  progress.finish();
  ::close(journal);
  if (write_failed) fail(command, "writing '" + journal_path.string() + "' failed (disk full?)");
  if (invalid > 0)
    std::cerr << "amsim study: " << invalid << " run" << (invalid == 1 ? " was" : "s were")
              << " not run because the drawn scenario is invalid (status invalid); first: " << first_invalid << "\n";

  writeOutputs(command, spec, dir, rows);
  fs::remove(journal_path, ec);
}

// ------------------------------------------------------------------- merge

struct MergeOptions {
  std::string out_dir;
  std::vector<std::string> shard_dirs;
};

std::string describeMissing(const std::vector<std::uint64_t>& missing) {
  std::string text;
  int ranges = 0;
  for (std::size_t k = 0; k < missing.size();) {
    std::size_t end = k;
    while (end + 1 < missing.size() && missing[end + 1] == missing[end] + 1) ++end;
    if (++ranges > 20) {
      text += ", ...";
      break;
    }
    if (!text.empty()) text += ", ";
    text += std::to_string(missing[k]);
    if (end > k) text += "-" + std::to_string(missing[end]);
    k = end + 1;
  }
  return text;
}

void mergeCommand(const MergeOptions& o) {
  const std::string command = "study merge";
  std::optional<StudySpec> spec;
  std::string first_dir;
  std::map<std::uint64_t, study::ParsedRow> rows;
  for (const auto& dir_name : o.shard_dirs) {
    const fs::path dir(dir_name);
    if (!fs::exists(dir / "spec.json")) fail(command, "'" + dir_name + "' holds no spec.json: not a study output folder");
    StudySpec shard_spec = parseSpec(command, readJsonFile(command, dir / "spec.json", "spec"), dir);
    if (!spec) {
      spec = std::move(shard_spec);
      first_dir = dir_name;
    } else if (shard_spec.hash != spec->hash) {
      fail(command, "refusing to merge different studies: '" + dir_name + "' has spec hash " + shard_spec.hash + ", '" +
                        first_dir + "' has " + spec->hash);
    }
    readRows(*spec, dir / "results.csv", RowFile::kResults, rows, command);
    readRows(*spec, dir / kJournal, RowFile::kJournal, rows, command);  // a shard that was stopped: its rows so far
  }
  std::vector<std::uint64_t> missing;
  for (std::uint64_t i = 0; i < spec->runCount(); ++i)
    if (!rows.contains(i)) missing.push_back(i);
  if (!missing.empty())
    fail(command, std::to_string(missing.size()) + " of " + std::to_string(spec->runCount()) +
                      " runs are missing (indices " + describeMissing(missing) +
                      "); rerun their shards (amsim study SPEC --out SHARD_DIR --shard I/N resumes) and merge again");
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) fail(command, "cannot create --out '" + o.out_dir + "': " + ec.message());
  writeOutputs(command, *spec, o.out_dir, rows);
}

}  // namespace

void addStudyCommand(CLI::App& app) {
  auto options = std::make_shared<StudyOptions>();
  CLI::App* study = app.add_subcommand("study", "run a parameter sweep / Monte Carlo study (docs/studies.md)");
  study->add_option("spec", options->spec_file, "the study spec (JSON, docs/study.schema.json)");
  study->add_option("--out", options->out_dir, "output folder (default: <spec name>-study); rerun with it to resume");
  study->add_option("--jobs", options->jobs, "worker threads (default: every CPU this process may use)")
      ->check(CLI::PositiveNumber);
  study->add_option("--shard", options->shard, "run only the runs with index % N == I (default: from SLURM_ARRAY_TASK_ID/COUNT)");

  study->add_flag("--count", options->count_only, "print the number of runs and exit (to size a Slurm array)");

  auto merge_options = std::make_shared<MergeOptions>();
  CLI::App* merge = study->add_subcommand("merge", "combine shard folders into one results.csv/summary.json");
  merge->add_option("--out", merge_options->out_dir, "the merged output folder")->required();
  merge->add_option("shard_dirs", merge_options->shard_dirs, "the shards' output folders")->required();
  merge->callback([merge_options] { mergeCommand(*merge_options); });

  study->callback([options, merge] {
    if (merge->parsed()) return;
    studyCommand(*options);
  });
}

}  // namespace amsim::cli
