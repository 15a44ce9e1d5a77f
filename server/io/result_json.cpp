#include "server/io/result_json.hpp"

#include <charconv>
#include <cmath>

namespace amsim::io {

namespace {

Json finiteOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

// The name of coordinate i: the vehicle's when given, else positional (the paper's 8).
std::string nameOf(const CoordinateNames& names, int i) {
  return i < static_cast<int>(names.size()) ? names[i] : coordinateLabel(i);
}

template <class Get>
Json perCoordinate(int coordinates, const CoordinateNames& names, Get get) {
  Json out = Json::object();
  for (int i = 0; i < coordinates; ++i) out[nameOf(names, i)] = finiteOrNull(get(i));
  return out;
}

Json coordinateValues(const VecN& v) {
  Json out = Json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(finiteOrNull(v[i]));
  return out;
}

// Shortest text that reads back to the same double, so CSV round-trips exactly.
void appendNumber(std::string& out, double v) {
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, result.ptr);
}

const char* positionUnit(bool linear) { return linear ? "m" : "rad"; }
const char* velocityUnit(bool linear) { return linear ? "m/s" : "rad/s"; }
const char* forceUnit(bool linear) { return linear ? "N" : "N m"; }

}  // namespace

Json metricsToJson(const sim::MetricsSummary& m, const CoordinateNames& names) {
  const auto& c = m.coordinates;
  const auto& u = m.inputs;
  const int n = static_cast<int>(c.size());
  auto perCoordinate = [&](auto get) { return io::perCoordinate(n, names, get); };
  return {
      {"rms", perCoordinate([&](int i) { return c[i].rms; })},
      {"max_abs", perCoordinate([&](int i) { return c[i].max_abs; })},
      {"final", perCoordinate([&](int i) { return c[i].final; })},
      {"settling_time", perCoordinate([&](int i) { return c[i].settling_time; })},
      {"chattering", perCoordinate([&](int i) { return u[i].chattering; })},
      {"peak_u", perCoordinate([&](int i) { return u[i].peak_abs; })},
      {"integral_u_sq", perCoordinate([&](int i) { return u[i].integral_sq; })},
      {"saturated_fraction", perCoordinate([&](int i) { return u[i].saturated_fraction; })},
  };
}

Json runResultToJson(const sim::RunResult& r, const CoordinateNames& names) {
  Json out = {{"status", r.status == sim::RunStatus::kFinished ? "finished" : "diverged"},
              {"t_end", r.t_end},
              {"steps", r.steps}};
  if (!r.message.empty()) out["message"] = r.message;
  out.update(metricsToJson(r.metrics, names));
  return out;
}

Json sampleToJson(const sim::Sample& s) {
  return {{"type", "sample"},     {"step", s.step},        {"t", s.t},
          {"xi", coordinateValues(s.xi)},   {"xi_dot", coordinateValues(s.xi_dot)}, {"xi_ref", coordinateValues(s.xi_ref)},
          {"e", coordinateValues(s.e)},     {"u", coordinateValues(s.u)},       {"f_hat", coordinateValues(s.f_hat)},
          {"f", coordinateValues(s.f)},     {"s", coordinateValues(s.s)},
          {"c_hat", Json::array({s.c_hat[0], s.c_hat[1], s.c_hat[2]})}};
}

std::string csvHeader(const CoordinateNames& names, const std::vector<bool>& linear) {
  std::string h = "t [s],step";
  const int n = names.empty() ? kDof : static_cast<int>(names.size());
  auto group = [&](const char* prefix, const char* suffix, const char* (*unit)(bool)) {
    for (int i = 0; i < n; ++i) {
      h += ',';
      h += prefix;
      h += nameOf(names, i);
      h += suffix;
      h += " [";
      h += unit(i < static_cast<int>(linear.size()) ? linear[i] : i < 3);
      h += ']';
    }
  };
  group("", "", positionUnit);
  group("", "_dot", velocityUnit);
  group("", "_ref", positionUnit);
  group("e_", "", positionUnit);
  group("u_", "", forceUnit);
  group("f_hat_", "", forceUnit);
  group("f_", "", forceUnit);
  group("s_", "", velocityUnit);
  h += ",c1 [-],c2 [-],c3 [-]\n";
  return h;
}

void appendCsvRow(std::string& out, const sim::Sample& s) {
  appendNumber(out, s.t);
  out += ',';
  out += std::to_string(s.step);
  for (const VecN* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s})
    for (int i = 0; i < v->size(); ++i) {
      out += ',';
      appendNumber(out, (*v)[i]);
    }
  for (int i = 0; i < 3; ++i) {
    out += ',';
    appendNumber(out, s.c_hat[i]);
  }
  out += '\n';
}

Json convergenceToJson(const sim::ConvergenceReport& report) {
  Json out = Json::object();
  for (int m = 0; m < sim::kConvergenceMetricCount; ++m) {
    Json metric = Json::object();
    for (std::size_t i = 0; i < report.entries[m].size(); ++i) {
      const sim::ConvergenceEntry& e = report.entries[m][i];
      metric[report.coordinate_names[i]] = {{"relative_change", finiteOrNull(e.relative_change)},
                                                  {"order", finiteOrNull(e.order)},
                                                  {"error_estimate", finiteOrNull(e.error_estimate)},
                                                  {"converged", e.converged}};
    }
    out[sim::kConvergenceMetrics[m]] = std::move(metric);
  }
  return out;
}

}  // namespace amsim::io
