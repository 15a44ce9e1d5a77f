// A study: one base scenario, a list of controllers, a grid of parameter values and random
// draws of others, expanded into numbered runs (docs/studies.md, docs/study.schema.json).
// Run i's scenario is a pure function of (spec, i), so any subset of runs can be computed
// anywhere, in any order, and merged; rerunning run i gives the same samples bit for bit.
#pragma once

#include "sim/core/error.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace amsim::study {

using Json = nlohmann::json;

enum class Distribution { kUniform, kNormal, kLogUniform };

struct GridAxis {
  std::string path;         // a --set path: "controller.gains.k", "initial.xi[2]"
  std::vector<Json> values;
};

struct RandomAxis {
  std::string path;
  Distribution dist = Distribution::kUniform;
  double a = 0.0;  // uniform, loguniform: low; normal: mean
  double b = 1.0;  // uniform, loguniform: high; normal: std
};

struct StudySpec {
  Json base;                             // the scenario document every run starts from
  std::vector<std::string> controllers;  // run order: controller, then grid point, then sample
  std::vector<GridAxis> grid;            // by path; the first axis varies slowest
  std::vector<RandomAxis> random;        // by path
  std::uint64_t samples = 1;
  std::uint64_t seed = 0;
  // Each run is also checked at dt/2 and dt/4 (sim::checkConvergence): its row gets
  // `converged` and `convergence.worst`, and the row's metrics stay those of the dt-run.
  bool convergence = false;
  // The base vehicle's coordinate names (sim::coordinateNames): the per-coordinate columns
  // of results.csv. Every run has the base's vehicle's count.
  std::vector<std::string> coordinates;
  int coordinateCount() const { return static_cast<int>(coordinates.size()); }
  Json canonical;    // the spec with the base resolved and every default filled in
  std::string hash;  // 16 hex digits of the canonical spec: shards of one study share it

  std::uint64_t gridPoints() const;  // product of the axes' sizes (1 without a grid)
  std::uint64_t runCount() const;    // controllers x grid points x samples
  // Every varied path, grid axes first: the parameter columns of results.csv.
  std::vector<std::string> parameterPaths() const;
};

// Loads a base given as a string that is not a preset (a file name); null: refuse such bases.
using BaseLoader = std::function<Json(const std::string& name)>;

// Parses and checks a spec document: every path is tried on the base with every
// controller, so an unknown path, a list index out of range, an empty grid, a non-finite
// value or samples = 0 is an amsim::Error naming the spec's field ("grid.initial.xi[9]").
StudySpec parseStudySpec(const Json& document, const BaseLoader& load_base = nullptr);

struct RunPoint {
  std::uint64_t index = 0;
  std::size_t controller = 0;   // into spec.controllers
  std::uint64_t grid_point = 0; // 0 .. gridPoints()-1
  std::uint64_t sample = 0;     // 0 .. samples-1
  std::vector<Json> values;     // one per parameterPaths() entry
};

// Run `index`'s place and parameter values. The random draws depend on (seed, grid point,
// sample, path) only, so every controller meets the same draws.
RunPoint runPoint(const StudySpec& spec, std::uint64_t index);

// The scenario document of a run: the base, each parameter set by its path, then
// controller.type, exactly as `amsim run --set path=value --controller c` builds it.
Json runDocument(const StudySpec& spec, const RunPoint& point);

// The grid point's values, one per grid axis.
std::vector<Json> gridValues(const StudySpec& spec, std::uint64_t grid_point);

}  // namespace amsim::study
