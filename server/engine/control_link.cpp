#include "server/engine/control_link.hpp"


namespace amsim::engine {

using nlohmann::json;

json ControlLink::toJson(bool waiting, std::size_t applied_count) const {
  return {{"transport", std::string(sim::controlChoiceName(settings.transport))},
          {"sync", std::string(sim::controlChoiceName(settings.sync))},
          {"connected", connected()},
          {"waiting", waiting},
          {"requests", counters.requests},
          {"commands", counters.commands},
          {"late", counters.late},
          {"ignored", counters.ignored},
          {"rejected", counters.rejected},
          {"timeouts", counters.timeouts},
          {"connects", counters.connects},
          {"applied", applied_count},
          {"round_trip",
           {{"p50", round_trip.quantile(0.5)},
            {"p99", round_trip.quantile(0.99)},
            {"max", round_trip.max()},
            {"resolution", LatenessHistogram::resolution()},
            {"count", round_trip.count()}}}};
}

}  // namespace amsim::engine
