// A scenario value failed validation. `field` is its dotted path from the scenario root
// (e.g. "controller.sample_period", "model.links.1.length"), the same path the JSON
// scenario uses, so every front end can point at the offending field.
#pragma once

#include <stdexcept>
#include <string>

namespace amsim::sim {

class ConfigError : public std::invalid_argument {
 public:
  ConfigError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

}  // namespace amsim::sim
