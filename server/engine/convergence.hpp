// The engine's names for the discretization check (sim/convergence.hpp) and its JSON
// (io::convergenceToJson). Only engine/session.cpp still includes this header: it was being
// changed elsewhere when the check moved down to sim/; once it includes those two headers
// itself, this file goes.
#pragma once

#include "server/io/result_json.hpp"
#include "sim/convergence.hpp"

namespace amsim::engine {

using io::convergenceToJson;
using sim::checkConvergence;
using sim::ConvergenceCallbacks;
using sim::ConvergenceCancelled;
using sim::ConvergenceReport;

}  // namespace amsim::engine
