// One of the three control laws, chosen at run time, held by value (no heap) so a
// session's whole controller state copies and replays exactly.
#pragma once

#include "control/anftsmc.hpp"
#include "control/nftsmc.hpp"
#include "control/smc.hpp"

#include <optional>
#include <string_view>
#include <variant>

namespace amsim::control {

enum class ControllerType { kAnftsmc, kNftsmc, kSmc };

std::string_view controllerName(ControllerType type);
std::optional<ControllerType> controllerFromName(std::string_view name);

// The gains of whichever law is in use.
using ControllerGains = std::variant<Anftsmc::Gains, Nftsmc::Gains, Smc::Gains>;

// The law's defaults, for the paper's 8 coordinates or, with `coordinates`, resized by the
// rule of gainsForCoordinates.
ControllerGains defaultGains(ControllerType type, int coordinates = kDof);
ControllerType gainsType(const ControllerGains& gains);
// The coordinate count the gains are for (their per-coordinate vectors' size).
int gainCoordinates(const ControllerGains& gains);
// The gains resized to `coordinates` by the rule in control/gains.hpp (gainsForCoordinates).
ControllerGains gainsForCoordinates(const ControllerGains& gains, int coordinates);

class Controller {
 public:
  // Throws a rangeError (path: the gain's name) when the gains are invalid for their law.
  explicit Controller(const ControllerGains& gains,
                      Discretization discretization = Discretization::kExplicit);

  ControllerType type() const;
  Discretization discretization() const { return discretization_; }
  ControllerGains gains() const;
  // Throws a rangeError (path: the gain's name) and keeps the old gains when the new ones
  // are invalid; std::invalid_argument when they belong to another law (a caller's mistake:
  // gains from outside are read for the law in use).
  void setGains(const ControllerGains& gains);

  void reset();
  ControlOutput update(const ControlInput& in, double dt);

 private:
  Discretization discretization_;
  std::variant<Anftsmc, Nftsmc, Smc> law_;
};

}  // namespace amsim::control
