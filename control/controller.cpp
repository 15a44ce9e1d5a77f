#include "control/controller.hpp"

#include <stdexcept>
#include <string>

namespace amsim::control {

std::string_view controllerName(ControllerType type) {
  switch (type) {
    case ControllerType::kAnftsmc: return "anftsmc";
    case ControllerType::kNftsmc: return "nftsmc";
    case ControllerType::kSmc: return "smc";
  }
  return "unknown";
}

std::optional<ControllerType> controllerFromName(std::string_view name) {
  if (name == "anftsmc") return ControllerType::kAnftsmc;
  if (name == "nftsmc") return ControllerType::kNftsmc;
  if (name == "smc") return ControllerType::kSmc;
  return std::nullopt;
}

namespace {
// The law whose Gains struct `G` is (only its type is used: decltype(lawOf(g))).
Anftsmc lawOf(const Anftsmc::Gains&);
Nftsmc lawOf(const Nftsmc::Gains&);
Smc lawOf(const Smc::Gains&);
}  // namespace

ControllerGains defaultGains(ControllerType type, int coordinates) {
  ControllerGains gains = Anftsmc::Gains{};
  switch (type) {
    case ControllerType::kAnftsmc: gains = Anftsmc::Gains{}; break;
    case ControllerType::kNftsmc: gains = Nftsmc::Gains{}; break;
    case ControllerType::kSmc: gains = Smc::Gains{}; break;
  }
  return gainsForCoordinates(gains, coordinates);
}

int gainCoordinates(const ControllerGains& gains) {
  return std::visit(
      [](const auto& g) {
        for (const auto& field : decltype(lawOf(g))::gainTable())
          if (field.per_coordinate) return static_cast<int>((g.*(field.per_coordinate)).size());
        return kDof;
      },
      gains);
}

ControllerGains gainsForCoordinates(const ControllerGains& gains, int coordinates) {
  return std::visit(
      [coordinates](const auto& g) -> ControllerGains {
        return control::gainsForCoordinates(g, decltype(lawOf(g))::gainTable(), coordinates);
      },
      gains);
}

ControllerType gainsType(const ControllerGains& gains) {
  return static_cast<ControllerType>(gains.index());
}

namespace {
std::variant<Anftsmc, Nftsmc, Smc> makeLaw(const ControllerGains& gains, Discretization d) {
  return std::visit(
      [d](const auto& g) -> std::variant<Anftsmc, Nftsmc, Smc> {
        using G = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<G, Anftsmc::Gains>) return Anftsmc(g, d);
        else if constexpr (std::is_same_v<G, Nftsmc::Gains>) return Nftsmc(g, d);
        else return Smc(g, d);
      },
      gains);
}
}  // namespace

Controller::Controller(const ControllerGains& gains, Discretization discretization)
    : discretization_(discretization), law_(makeLaw(gains, discretization)) {}

ControllerType Controller::type() const { return static_cast<ControllerType>(law_.index()); }

ControllerGains Controller::gains() const {
  return std::visit([](const auto& law) -> ControllerGains { return law.gains(); }, law_);
}

void Controller::setGains(const ControllerGains& gains) {
  if (gains.index() != law_.index())
    throw std::invalid_argument("gains for " + std::string(controllerName(gainsType(gains))) + " given to a " +
                                std::string(controllerName(type())) + " controller");
  std::visit(
      [&](auto& law) {
        using G = std::decay_t<decltype(law.gains())>;
        law.setGains(std::get<G>(gains));
      },
      law_);
}

void Controller::reset() {
  std::visit([](auto& law) { law.reset(); }, law_);
}

ControlOutput Controller::update(const ControlInput& in, double dt) {
  return std::visit([&](auto& law) { return law.update(in, dt); }, law_);
}

}  // namespace amsim::control
