// GET /metrics: the server's figures in the Prometheus text exposition format (0.0.4).
#pragma once

#include "server/engine/session_manager.hpp"

#include <string>

namespace amsim::net {

std::string prometheusMetrics(const engine::SessionManager& sessions);

}  // namespace amsim::net
