#include "server/study/study_spec.hpp"

#include "server/io/json_read.hpp"
#include "server/io/scenario_json.hpp"
#include "server/io/set_path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <set>

namespace amsim::study {

namespace {

using io::failField;

constexpr std::uint64_t kMaxRuns = 100'000'000;  // beyond this a spec is surely a typo

// The canonical spec's fingerprint (FNV-1a 64): identifies a study, not a secret.
std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char ch : text) h = (h ^ ch) * 0x100000001b3ull;
  return h;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A uniform double in (0, 1) from 53 random bits; never 0, so log() is safe.
double unitInterval(std::uint64_t bits) { return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53; }

void requireFinite(const Json& value, const std::string& path) {
  if (value.is_number_float() && !std::isfinite(value.get<double>()))
    failField(path, "expected a finite number, got " + io::showValue(value), "invalid_value");
  if (value.is_array())
    for (std::size_t k = 0; k < value.size(); ++k) requireFinite(value[k], io::joinPath(path, std::to_string(k)));
  if (value.is_object())
    for (const auto& [key, v] : value.items()) requireFinite(v, io::joinPath(path, key));
}

double finiteNumber(const Json& object, const char* key, const std::string& path) {
  const std::string field = io::joinPath(path, key);
  if (!object.contains(key)) failField(field, std::string(key) + ": missing (a finite number)", "missing_field");
  const double v = io::readNumber(object[key], field);
  if (!std::isfinite(v)) failField(field, "expected a finite number", "invalid_value");
  return v;
}

RandomAxis randomAxisFromJson(const std::string& axis_path, const Json& j, const std::string& path) {
  io::requireObject(j, path);
  if (!j.contains("dist")) failField(io::joinPath(path, "dist"), "dist: missing (uniform, normal or loguniform)", "missing_field");
  const std::string dist = io::readString(j["dist"], io::joinPath(path, "dist"));
  RandomAxis axis;
  axis.path = axis_path;
  if (dist == "uniform" || dist == "loguniform") {
    io::rejectUnknownKeys(j, path, {"dist", "low", "high"});
    axis.dist = dist == "uniform" ? Distribution::kUniform : Distribution::kLogUniform;
    axis.a = finiteNumber(j, "low", path);
    axis.b = finiteNumber(j, "high", path);
    if (!(axis.a < axis.b)) failField(io::joinPath(path, "high"), "high must be greater than low", "out_of_range");
    if (axis.dist == Distribution::kLogUniform && !(axis.a > 0.0))
      failField(io::joinPath(path, "low"), "a loguniform low must be > 0", "out_of_range");
  } else if (dist == "normal") {
    io::rejectUnknownKeys(j, path, {"dist", "mean", "std"});
    axis.dist = Distribution::kNormal;
    axis.a = finiteNumber(j, "mean", path);
    axis.b = finiteNumber(j, "std", path);
    if (!(axis.b > 0.0)) failField(io::joinPath(path, "std"), "std must be > 0", "out_of_range");
  } else {
    failField(io::joinPath(path, "dist"), "unknown distribution '" + dist + "'; expected uniform, normal or loguniform",
              "invalid_value");
  }
  return axis;
}

Json randomAxisToJson(const RandomAxis& a) {
  switch (a.dist) {
    case Distribution::kUniform: return {{"dist", "uniform"}, {"low", a.a}, {"high", a.b}};
    case Distribution::kLogUniform: return {{"dist", "loguniform"}, {"low", a.a}, {"high", a.b}};
    case Distribution::kNormal: return {{"dist", "normal"}, {"mean", a.a}, {"std", a.b}};
  }
  return nullptr;
}

double draw(const RandomAxis& axis, std::uint64_t seed, std::uint64_t grid_point, std::uint64_t sample) {
  std::uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ grid_point);
  h = splitmix64(h ^ sample);
  h = splitmix64(h ^ fnv1a(axis.path));
  const double u = unitInterval(h);
  switch (axis.dist) {
    case Distribution::kUniform: return axis.a + (axis.b - axis.a) * u;
    case Distribution::kLogUniform: return std::exp(std::log(axis.a) + (std::log(axis.b) - std::log(axis.a)) * u);
    case Distribution::kNormal: {
      const double u2 = unitInterval(splitmix64(h));  // Box-Muller: libm only, no library RNG
      return axis.a + axis.b * std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * u2);
    }
  }
  return axis.a;
}

// A scenario document the reader must accept: the error, if any, is reported at the spec
// field `field` with the controller and path that broke it.
// `coordinates`: when not null, the run must have that many (a study's table has one set of
// per-coordinate columns); the base's count is returned.
int tryScenario(const Json& document, const std::string& field, const std::string& what, int coordinates = 0) {
  sim::Scenario s;
  try {
    s = io::scenarioFromJson(document);
  } catch (const Error& e) {
    throw Error(e.kind(), e.code(),
                field + ": " + what + ": " + e.what() + (e.path().empty() ? "" : " [scenario field " + e.path() + "]"),
                field);
  }
  if (!std::isfinite(s.duration))
    failField(field, field + ": " + what + ": a study needs a finite duration", "out_of_range");
  if (coordinates > 0 && s.coordinates() != coordinates)
    failField(field, field + ": " + what + ": a vehicle of " + std::to_string(s.coordinates()) +
                         " coordinates; the base's has " + std::to_string(coordinates) +
                         " (a study's runs share one vehicle's columns)",
              "out_of_range");
  return s.coordinates();
}

Json withController(Json document, const std::string& controller) {
  io::setPathValue(document, "controller.type", controller);
  return document;
}

Json resolveBase(const Json& doc, const BaseLoader& load_base) {
  if (!doc.contains("base")) return Json{{"preset", "paper"}};
  const Json& base = doc["base"];
  if (base.is_object()) return base;
  if (!base.is_string()) failField("base", "expected a scenario object, a preset name or a scenario file name", "invalid_type");
  const std::string name = base.get<std::string>();
  if (io::isPreset(name)) return Json{{"preset", name}};
  if (!load_base) failField("base", "'" + name + "' is not a preset; give the scenario inline as an object", "invalid_value");
  Json loaded = load_base(name);
  if (!loaded.is_object()) failField("base", "the scenario file '" + name + "' does not hold a JSON object", "invalid_type");
  return loaded;
}

}  // namespace

std::uint64_t StudySpec::gridPoints() const {
  std::uint64_t n = 1;
  for (const auto& axis : grid) n *= axis.values.size();
  return n;
}

std::uint64_t StudySpec::runCount() const { return controllers.size() * gridPoints() * samples; }

std::vector<std::string> StudySpec::parameterPaths() const {
  std::vector<std::string> paths;
  for (const auto& axis : grid) paths.push_back(axis.path);
  for (const auto& axis : random) paths.push_back(axis.path);
  return paths;
}

StudySpec parseStudySpec(const Json& doc, const BaseLoader& load_base) {
  io::requireObject(doc, "");
  io::rejectUnknownKeys(doc, "", {"base", "controllers", "grid", "random", "samples", "seed", "convergence"});
  StudySpec spec;
  spec.base = resolveBase(doc, load_base);
  requireFinite(spec.base, "base");
  const int coordinates = tryScenario(spec.base, "base", "the base scenario");
  const sim::Scenario base_scenario = io::scenarioFromJson(spec.base);
  spec.coordinates = sim::coordinateNames(base_scenario);
  const std::string base_controller = std::string(control::controllerName(base_scenario.controllerType()));

  if (doc.contains("controllers")) {
    const Json& list = doc["controllers"];
    if (!list.is_array() || list.empty())
      failField("controllers", "expected a non-empty array of anftsmc, nftsmc, smc", "invalid_type");
    std::set<std::string> seen;
    for (std::size_t k = 0; k < list.size(); ++k) {
      const std::string path = "controllers." + std::to_string(k);
      const std::string name = io::readString(list[k], path);
      if (name != "anftsmc" && name != "nftsmc" && name != "smc")
        failField(path, "unknown controller '" + name + "'; expected anftsmc, nftsmc or smc", "invalid_value");
      if (!seen.insert(name).second) failField(path, "controller '" + name + "' is listed twice", "invalid_value");
      spec.controllers.push_back(name);
    }
  } else {
    spec.controllers = {base_controller};
  }

  auto checkPath = [](const std::string& path, const std::string& field) {
    try {
      io::splitSetPath(path);
    } catch (const Error& e) {
      failField(field, field + ": " + e.what(), "invalid_value");
    }
    if (path == "controller.type" || path.rfind("controller.type", 0) == 0)
      failField(field, field + ": vary the controller with \"controllers\", not a path", "invalid_value");
  };

  if (doc.contains("grid")) {
    const Json& grid = doc["grid"];
    io::requireObject(grid, "grid");
    for (const auto& [path, values] : grid.items()) {
      const std::string field = "grid." + path;
      checkPath(path, field);
      if (!values.is_array()) failField(field, field + ": expected an array of values", "invalid_type");
      if (values.empty()) failField(field, field + ": the grid axis has no values", "invalid_length");
      GridAxis axis{path, {}};
      for (std::size_t k = 0; k < values.size(); ++k) {
        requireFinite(values[k], field + "." + std::to_string(k));
        axis.values.push_back(values[k]);
      }
      spec.grid.push_back(std::move(axis));
    }
  }
  if (doc.contains("random")) {
    const Json& random = doc["random"];
    io::requireObject(random, "random");
    for (const auto& [path, dist] : random.items()) {
      const std::string field = "random." + path;
      checkPath(path, field);
      if (doc.contains("grid") && doc["grid"].contains(path))
        failField(field, field + ": the path is also a grid axis", "invalid_value");
      spec.random.push_back(randomAxisFromJson(path, dist, field));
    }
  }
  if (doc.contains("samples")) {
    const long long n = io::readInteger(doc["samples"], "samples");
    if (n < 1) failField("samples", "samples must be at least 1", "out_of_range");
    spec.samples = static_cast<std::uint64_t>(n);
  }
  if (doc.contains("seed")) {
    const long long s = io::readInteger(doc["seed"], "seed");
    if (s < 0) failField("seed", "seed must be a whole number >= 0", "out_of_range");
    spec.seed = static_cast<std::uint64_t>(s);
  }
  if (doc.contains("convergence")) {
    if (!doc["convergence"].is_boolean()) failField("convergence", "convergence must be true or false", "invalid_type");
    spec.convergence = doc["convergence"].get<bool>();
  }
  {
    long double runs = static_cast<long double>(spec.controllers.size()) * spec.samples;
    for (const auto& axis : spec.grid) runs *= axis.values.size();
    if (runs > kMaxRuns) failField("samples", "the study has more than 1e8 runs", "out_of_range");
  }

  // Every path with every controller, so a typo fails now, not after hours of runs.
  for (const auto& controller : spec.controllers) {
    const Json base = withController(spec.base, controller);
    tryScenario(base, "controllers", "controller " + controller, coordinates);
    for (const auto& axis : spec.grid) {
      for (std::size_t k = 0; k < axis.values.size(); ++k) {
        const std::string field = "grid." + axis.path;
        Json document = spec.base;
        try {
          io::setPathValue(document, axis.path, axis.values[k]);
        } catch (const Error& e) {
          throw Error(e.kind(), e.code(), field + ": " + e.what(), field);
        }
        tryScenario(withController(document, controller), field,
                    "value " + io::showValue(axis.values[k]) + " with controller " + controller, coordinates);
      }
    }
    for (const auto& axis : spec.random) {
      const std::string field = "random." + axis.path;
      Json document = spec.base;
      const double typical = axis.dist == Distribution::kNormal ? axis.a : std::midpoint(axis.a, axis.b);
      try {
        io::setPathValue(document, axis.path, typical);
      } catch (const Error& e) {
        throw Error(e.kind(), e.code(), field + ": " + e.what(), field);
      }
      tryScenario(withController(document, controller), field, "with controller " + controller, coordinates);
    }
  }

  Json grid = Json::object(), random = Json::object();
  for (const auto& axis : spec.grid) grid[axis.path] = axis.values;
  for (const auto& axis : spec.random) random[axis.path] = randomAxisToJson(axis);
  spec.canonical = {{"base", spec.base},     {"controllers", spec.controllers}, {"grid", grid},
                    {"random", random},      {"samples", spec.samples},         {"seed", spec.seed}};
  // Only when on, so the hash of a spec without it is what it always was.
  if (spec.convergence) spec.canonical["convergence"] = true;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(spec.canonical.dump())));
  spec.hash = hex;
  return spec;
}

std::vector<Json> gridValues(const StudySpec& spec, std::uint64_t grid_point) {
  std::vector<Json> values(spec.grid.size());
  for (std::size_t k = spec.grid.size(); k-- > 0;) {
    const auto n = spec.grid[k].values.size();
    values[k] = spec.grid[k].values[grid_point % n];
    grid_point /= n;
  }
  return values;
}

RunPoint runPoint(const StudySpec& spec, std::uint64_t index) {
  if (index >= spec.runCount()) throw fieldError("index", "run index out of range", "out_of_range");
  RunPoint p;
  p.index = index;
  p.sample = index % spec.samples;
  const std::uint64_t rest = index / spec.samples;
  p.grid_point = rest % spec.gridPoints();
  p.controller = static_cast<std::size_t>(rest / spec.gridPoints());
  p.values = gridValues(spec, p.grid_point);
  for (const auto& axis : spec.random) p.values.emplace_back(draw(axis, spec.seed, p.grid_point, p.sample));
  return p;
}

Json runDocument(const StudySpec& spec, const RunPoint& point) {
  Json document = spec.base;
  const auto paths = spec.parameterPaths();
  for (std::size_t k = 0; k < paths.size(); ++k) io::setPathValue(document, paths[k], point.values[k]);
  return withController(std::move(document), spec.controllers[point.controller]);
}

}  // namespace amsim::study
