// Run results, metrics and samples as JSON and CSV: the shapes `amsim run --json`, the
// session API and the telemetry stream share.
#pragma once

#include "sim/convergence.hpp"
#include "sim/metrics.hpp"
#include "sim/runner.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace amsim::io {

using Json = nlohmann::json;
// The vehicle's coordinate names (sim::coordinateNames); empty: the paper vehicle's, or
// positional names (q3, q4, ...) beyond them.
using CoordinateNames = std::vector<std::string>;

// {"rms": {x..q2}, "max_abs": {...}, "final": {...}, "settling_time": {...},
//  "chattering": {...}, "peak_u": {...}, "integral_u_sq": {...}}, keyed by coordinate name;
// NaN becomes null.
Json metricsToJson(const sim::MetricsSummary& metrics, const CoordinateNames& names = {});

// {"status": "finished"|"diverged", "t_end", "steps", "message"?} plus metricsToJson's
// fields at the top level (the `amsim run --json` object).
Json runResultToJson(const sim::RunResult& result, const CoordinateNames& names = {});

// The `convergence` object the CLI, fast sessions and studies report:
// {"rms": {"x": {"relative_change", "order", "error_estimate", "converged"}, ...}, ...};
// NaN becomes null.
Json convergenceToJson(const sim::ConvergenceReport& report);

// A telemetry frame: {"type": "sample", "step", "t", "xi", "xi_dot", "xi_ref", "e", "u",
// "f_hat", "f", "s", "c_hat"} with arrays in coordinate order.
Json sampleToJson(const sim::Sample& sample);

// CSV with a header row naming each column and its unit (`linear`: sim::linearCoordinates;
// the paper vehicle's without).
std::string csvHeader(const CoordinateNames& names = {}, const std::vector<bool>& linear = {});
void appendCsvRow(std::string& out, const sim::Sample& sample);

}  // namespace amsim::io
