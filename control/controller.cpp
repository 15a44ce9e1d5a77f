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

ControllerGains defaultGains(ControllerType type) {
  switch (type) {
    case ControllerType::kAnftsmc: return Anftsmc::Gains{};
    case ControllerType::kNftsmc: return Nftsmc::Gains{};
    case ControllerType::kSmc: return Smc::Gains{};
  }
  return Anftsmc::Gains{};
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
