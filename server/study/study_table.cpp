#include "server/study/study_table.hpp"

#include "server/io/scenario_json.hpp"
#include "sim/convergence.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace amsim::study {

namespace {

constexpr std::array<const char*, 5> kMetricGroups = {"rms", "max_abs", "final", "peak_u", "chattering"};
constexpr std::array<const char*, 3> kConvergenceColumns = {"converged", "convergence.worst", "convergence.worst_error"};
// An RMS at or below this is numerically negligible: its relative error says nothing.
constexpr double kNegligibleRms = 1e-4;

std::size_t extraColumns(const StudySpec& spec) { return spec.convergence ? kConvergenceColumns.size() : 0; }

}  // namespace

void applyConvergence(const sim::ConvergenceReport& report, RunOutcome& outcome) {
  bool converged = true;
  for (std::size_t i = 0; i < report.coordinate_names.size(); ++i) {
    if (!(std::abs(report.value(0, 0, i)) > kNegligibleRms)) continue;  // the row's own RMS
    const double finest = std::abs(report.value(2, 0, i));
    const sim::ConvergenceEntry& e = report.entries[0][i];
    converged = converged && e.converged;
    const double relative = std::isfinite(e.error_estimate) ? e.error_estimate / finest : HUGE_VAL;
    if (outcome.worst.empty() || relative > outcome.worst_error) {
      outcome.worst = "rms." + report.coordinate_names[i];
      outcome.worst_error = relative;
    }
  }
  outcome.converged = converged;
}

std::string invalidReason(const Error& e) {
  return std::string(e.what()) + (e.path().empty() ? "" : " [field " + e.path() + "]");
}

namespace {

// Shortest text that reads back to the same double; empty for NaN and infinities (null in
// `amsim run --json`).
void appendNumber(std::string& out, double v) {
  if (!std::isfinite(v)) return;
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, result.ptr);
}

void appendCsvField(std::string& out, const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) {
    out += text;
    return;
  }
  out += '"';
  for (char ch : text) {
    if (ch == '"') out += '"';
    out += ch;
  }
  out += '"';
}

void appendValue(std::string& out, const Json& value) {
  if (value.is_number_float()) appendNumber(out, value.get<double>());
  else if (value.is_number()) out += value.dump();
  else if (value.is_string()) appendCsvField(out, value.get<std::string>());
  else appendCsvField(out, value.dump());
}

double metricOf(const sim::MetricsSummary& m, int group, int i) {
  const auto& c = m.coordinates[i];
  const auto& u = m.inputs[i];
  switch (group) {
    case 0: return c.rms;
    case 1: return c.max_abs;
    case 2: return c.final;
    case 3: return u.peak_abs;
    default: return u.chattering;
  }
}

// Linear interpolation between order statistics (numpy's default), on sorted values.
double percentile(const std::vector<double>& sorted, double p) {
  const double pos = p * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - static_cast<double>(lo));
}

std::size_t firstMetricColumn(const StudySpec& spec) { return 2 + spec.parameterPaths().size() + 2; }

}  // namespace

RunOutcome runStudyRun(const StudySpec& spec, std::uint64_t index, const sim::RunCallbacks& callbacks) {
  const RunPoint point = runPoint(spec, index);
  RunOutcome outcome;
  sim::Scenario scenario;
  try {
    scenario = io::scenarioFromJson(runDocument(spec, point));
  } catch (const Error& e) {
    outcome.invalid_reason = invalidReason(e);
    return outcome;
  }
  if (!spec.convergence) {
    outcome.result = sim::runScenario(scenario, callbacks);
    return outcome;
  }
  sim::ConvergenceCallbacks check;
  if (callbacks.on_progress)
    check.on_progress = [&](int run, double f) {
      if (run == 2) callbacks.on_progress(f);  // the dt/4 run takes longest
    };
  try {
    sim::validateForConvergence(scenario);
  } catch (const Error& e) {
    outcome.invalid_reason = invalidReason(e);
    return outcome;
  }
  const sim::ConvergenceReport report = sim::checkConvergence(scenario, {}, check);
  outcome.result = report.runs[0];
  applyConvergence(report, outcome);
  return outcome;
}

std::string hashLine(const StudySpec& spec) { return "# amsim study " + spec.hash + "\n"; }

std::string resultsHeader(const StudySpec& spec) {
  std::string h = "index,controller";
  for (const auto& path : spec.parameterPaths()) {
    h += ',';
    appendCsvField(h, path);
  }
  h += ",status,t_end";
  for (const char* group : kMetricGroups)
    for (const auto& name : spec.coordinates) {
      h += ',';
      h += group;
      h += '.';
      h += name;
    }
  if (spec.convergence)
    for (const char* column : kConvergenceColumns) {
      h += ',';
      h += column;
    }
  h += '\n';
  return h;
}

std::string resultRow(const StudySpec& spec, const RunPoint& point, const RunOutcome& outcome) {
  std::string row = std::to_string(point.index);
  row += ',';
  row += spec.controllers[point.controller];
  for (const auto& value : point.values) {
    row += ',';
    appendValue(row, value);
  }
  if (!outcome.result) {
    row += ",invalid,";
    for (std::size_t k = 0; k < kMetricGroups.size() * spec.coordinates.size() + extraColumns(spec); ++k) row += ',';
    return row;
  }
  const sim::RunResult& r = *outcome.result;
  row += r.status == sim::RunStatus::kFinished ? ",finished," : ",diverged,";
  appendNumber(row, r.t_end);
  for (int g = 0; g < static_cast<int>(kMetricGroups.size()); ++g)
    for (int i = 0; i < spec.coordinateCount(); ++i) {
      row += ',';
      appendNumber(row, metricOf(r.metrics, g, i));
    }
  if (spec.convergence) {
    row += outcome.converged.value_or(false) ? ",true," : ",false,";
    row += outcome.worst;
    row += ',';
    appendNumber(row, outcome.worst_error);
  }
  return row;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') fields.back() += '"', ++i;
      else if (ch == '"') quoted = false;
      else fields.back() += ch;
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      fields.emplace_back();
    } else {
      fields.back() += ch;
    }
  }
  return fields;
}

std::optional<ParsedRow> parseRow(const StudySpec& spec, const std::string& line) {
  const std::vector<std::string> fields = splitCsv(line);
  const std::size_t metrics = firstMetricColumn(spec);
  if (fields.size() != metrics + kMetricGroups.size() * spec.coordinates.size() + extraColumns(spec)) return std::nullopt;
  ParsedRow row;
  const auto& index = fields[0];
  if (index.empty() || std::from_chars(index.data(), index.data() + index.size(), row.index).ptr != index.data() + index.size())
    return std::nullopt;
  if (row.index >= spec.runCount()) return std::nullopt;
  const RunPoint point = runPoint(spec, row.index);
  if (fields[1] != spec.controllers[point.controller]) return std::nullopt;
  row.status = fields[metrics - 2];
  if (row.status != "finished" && row.status != "diverged" && row.status != "invalid") return std::nullopt;
  row.rms.resize(spec.coordinates.size());
  for (int i = 0; i < spec.coordinateCount(); ++i) {
    const std::string& f = fields[metrics + i];
    row.rms[i] = std::nan("");
    if (!f.empty() && std::from_chars(f.data(), f.data() + f.size(), row.rms[i]).ptr != f.data() + f.size())
      return std::nullopt;
  }
  row.text = line;
  return row;
}

Json summarize(const StudySpec& spec, const std::vector<ParsedRow>& rows) {
  const std::uint64_t points = spec.gridPoints();
  const auto paths = spec.parameterPaths();
  struct Group {
    std::uint64_t count = 0, diverged = 0, invalid = 0;
    std::vector<std::vector<double>> rms;
  };
  std::vector<Group> groups(spec.controllers.size() * points, Group{0, 0, 0, std::vector<std::vector<double>>(spec.coordinates.size())});
  for (const ParsedRow& row : rows) {
    Group& g = groups[row.index / spec.samples];
    ++g.count;
    if (row.status == "diverged") ++g.diverged;
    if (row.status == "invalid") ++g.invalid;
    if (row.status != "finished") continue;
    for (int i = 0; i < spec.coordinateCount(); ++i) g.rms[i].push_back(row.rms[i]);
  }
  Json out_groups = Json::array();
  for (std::size_t k = 0; k < groups.size(); ++k) {
    Group& g = groups[k];
    if (g.count == 0) continue;
    Json grid = Json::object();
    const auto values = gridValues(spec, k % points);
    for (std::size_t a = 0; a < spec.grid.size(); ++a) grid[spec.grid[a].path] = values[a];
    Json rms = Json::object();
    for (int i = 0; i < spec.coordinateCount(); ++i) {
      std::vector<double>& v = g.rms[i];
      Json stats = {{"mean", nullptr}, {"median", nullptr}, {"p5", nullptr}, {"p95", nullptr}};
      if (!v.empty()) {
        double sum = 0.0;
        for (double x : v) sum += x;  // in index order: the same sum wherever the runs ran
        std::sort(v.begin(), v.end());
        stats = {{"mean", sum / static_cast<double>(v.size())},
                 {"median", percentile(v, 0.5)},
                 {"p5", percentile(v, 0.05)},
                 {"p95", percentile(v, 0.95)}};
      }
      rms[spec.coordinates[i]] = stats;
    }
    out_groups.push_back({{"controller", spec.controllers[k / points]},
                          {"grid", grid},
                          {"count", g.count},
                          {"diverged_fraction", static_cast<double>(g.diverged) / static_cast<double>(g.count)},
                          {"invalid", g.invalid},
                          {"rms", rms}});
  }
  return {{"spec_hash", spec.hash}, {"total_runs", spec.runCount()}, {"runs", rows.size()}, {"groups", out_groups}};
}

std::string summaryTable(const StudySpec& spec, const Json& summary) {
  std::ostringstream out;
  auto fmt = [](const Json& v) {
    if (!v.is_number()) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
    return std::string(buf);
  };
  char line[256];
  std::snprintf(line, sizeof line, "%-8s %-28s %6s %9s", "control", "grid point", "runs", "diverged");
  out << line;
  for (const auto& name : spec.coordinates) {
    std::snprintf(line, sizeof line, " %10s", ("rms " + name).c_str());
    out << line;
  }
  out << "\n";
  for (const Json& g : summary["groups"]) {
    std::string point;
    for (const auto& axis : spec.grid) {
      if (!point.empty()) point += ' ';
      point += axis.path + "=" + g["grid"][axis.path].dump();
    }
    if (point.empty()) point = "-";
    std::snprintf(line, sizeof line, "%-8s %-28s %6llu %8.1f%%", g["controller"].get<std::string>().c_str(), point.c_str(),
                  static_cast<unsigned long long>(g["count"].get<std::uint64_t>()),
                  100.0 * g["diverged_fraction"].get<double>());
    out << line;
    for (const auto& name : spec.coordinates) {
      std::snprintf(line, sizeof line, " %10s", fmt(g["rms"][name]["mean"]).c_str());
      out << line;
    }
    out << "\n";
  }
  if (spec.samples > 1) out << "(rms: the mean over each group's finished runs)\n";
  return out.str();
}

}  // namespace amsim::study
