#include "server/io/controller_catalog.hpp"

#include "server/io/json_read.hpp"
#include "sim/scenario.hpp"

#include <span>
#include <string>
#include <string_view>

namespace amsim::io {

namespace {

template <class Law>
Json gainTableJson() {
  Json gains = Json::array();
  const typename Law::Gains defaults{};
  for (const auto& f : Law::gainTable()) {
    Json g = {{"name", f.name},
              {"symbol", f.symbol},
              {"description", f.description},
              {"rule", f.rule == control::GainRule::kPositive ? "positive" : "non_negative"},
              {"per_coordinate", f.per_coordinate != nullptr}};
    g["default"] = f.per_coordinate ? compactCoordinates(defaults.*(f.per_coordinate)) : Json(defaults.*(f.scalar));
    gains.push_back(std::move(g));
  }
  return gains;
}

Json choiceJson(std::span<const std::string_view> names, std::string_view fallback) {
  Json values = Json::array();
  for (const std::string_view name : names) values.push_back(std::string(name));
  return {{"values", std::move(values)}, {"default", std::string(fallback)}};
}

// controller.external's settings for the catalogue: each one's values and default.
Json externalSettingsJson() {
  const sim::ExternalControlSettings defaults;
  return {{"transport", choiceJson(sim::kControlTransportNames, sim::controlChoiceName(defaults.transport))},
          {"sync", choiceJson(sim::kControlSyncNames, sim::controlChoiceName(defaults.sync))},
          {"timeout", {{"default", defaults.timeout}, {"min_exclusive", 0.0}, {"max", sim::kMaxControlTimeout}, {"unit", "s"}}},
          {"on_timeout", choiceJson(sim::kControlTimeoutActionNames, sim::controlChoiceName(defaults.on_timeout))}};
}

}  // namespace

Json controllersJson() {
  return Json::array({
      {{"type", "anftsmc"}, {"label", "ANFTSMC+NDO"},
       {"description", "adaptive nonsingular fast terminal sliding mode control (Xu et al. 2023)"},
       {"observer_default", true}, {"gains", gainTableJson<control::Anftsmc>()}},
      {{"type", "nftsmc"}, {"label", "NFTSMC"},
       {"description", "nonsingular fast terminal sliding mode control (the paper's baseline [20])"},
       {"observer_default", false}, {"gains", gainTableJson<control::Nftsmc>()}},
      {{"type", "smc"}, {"label", "SMC"},
       {"description", "conventional sliding mode control (the paper's baseline [21])"},
       {"observer_default", false}, {"gains", gainTableJson<control::Smc>()}},
      // Your own law, out of process (docs/external-control.md): no gains of its own here,
      // the settings of controller.external instead, with their defaults.
      {{"type", "external"}, {"label", "external controller"},
       {"description", "your own law over the controller socket or DDS, in lockstep or latest mode"},
       {"observer_default", false}, {"gains", Json::array()},
       {"external", externalSettingsJson()}},
  });
}

}  // namespace amsim::io
