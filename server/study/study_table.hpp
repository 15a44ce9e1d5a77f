// A study's results as text: one results.csv row per run and summary.json per controller
// and grid point. Numbers are written in their shortest exact form, and the summary is
// computed from rows read back from that text, so a merged study and an unsharded one
// give the same bytes.
#pragma once

#include "server/study/study_spec.hpp"
#include "sim/convergence.hpp"
#include "sim/runner.hpp"

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace amsim::study {

// What one run gave: a result, or the reason its scenario was rejected (a random draw
// outside a field's range).
struct RunOutcome {
  std::optional<sim::RunResult> result;
  std::string invalid_reason;
  // With spec.convergence: whether every coordinate's RMS is converged to 1% (those at or
  // below 1e-4, numerically negligible, aside), and the RMS entry with the largest
  // estimated relative discretization error ("rms.q2") and that error.
  std::optional<bool> converged;
  std::string worst;
  double worst_error = 0.0;
};

// The study's view of a convergence report: converged when every coordinate's RMS is
// (the negligible ones aside), and the worst RMS entry. Shared by runStudyRun and the
// server's sliced runs, so their rows agree.
void applyConvergence(const sim::ConvergenceReport& report, RunOutcome& outcome);
// The invalid_reason of a run whose scenario was rejected.
std::string invalidReason(const Error& e);

// Runs `index` of the spec in the calling thread.
RunOutcome runStudyRun(const StudySpec& spec, std::uint64_t index, const sim::RunCallbacks& callbacks = {});

// The header row, results.csv's first line (any CSV reader's defaults read it as the
// header): index, controller, the parameter paths, status, t_end, rms.x .. rms.q2,
// max_abs.*, final.*, peak_u.*, chattering.*, and with spec.convergence converged,
// convergence.worst, convergence.worst_error; with its line end. The study's identity is
// its spec.json (the canonical spec, whose hash this is), never a line of the CSV.
std::string resultsHeader(const StudySpec& spec);
// "# amsim study <hash>\n": the first line of a study's journal (runs.journal, never read
// as CSV), and of results.csv as earlier
// versions wrote it (still read when resuming or merging).
std::string hashLine(const StudySpec& spec);

// One row, without its line end. Status is finished, diverged or invalid.
std::string resultRow(const StudySpec& spec, const RunPoint& point, const RunOutcome& outcome);

// The fields of a row summary.json needs.
struct ParsedRow {
  std::uint64_t index = 0;
  std::string status;
  std::vector<double> rms;  // one per coordinate (spec.coordinates)
  std::string text;  // the row as written
};

// Reads one row back; nullopt when it is not a complete row of this spec (a line cut off
// by a kill, another study's row).
std::optional<ParsedRow> parseRow(const StudySpec& spec, const std::string& line);

// summary.json: {"spec_hash", "total_runs", "runs", "groups": [{"controller", "grid",
// "count", "diverged_fraction", "invalid", "rms": {x: {mean, median, p5, p95}, ...}}]};
// `rows` sorted by index. Statistics are over finished runs (null when there are none).
Json summarize(const StudySpec& spec, const std::vector<ParsedRow>& rows);

// The summary as a fixed-width table for a terminal.
std::string summaryTable(const StudySpec& spec, const Json& summary);

// Splits a CSV line (double quotes around fields holding commas or quotes).
std::vector<std::string> splitCsv(const std::string& line);

}  // namespace amsim::study
