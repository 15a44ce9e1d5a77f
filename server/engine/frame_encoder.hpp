// A subscriber's own wire format. A plain subscriber of a session gets the stream's JSON
// sample frames and event texts; a subscriber with an encoder (a Foxglove client) gets
// whatever its encoder pushes instead. The session calls the encoder on its worker with
// the session's lock held, so an encoder must be quick, must not block and must not call
// back into the session; a cache shared by the encoders of one session needs no lock of
// its own for the same reason.
#pragma once

#include "server/engine/client_channel.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

namespace amsim::engine {

class FrameEncoder {
 public:
  virtual ~FrameEncoder() = default;
  // A sample that is due for this subscriber (at its rate).
  virtual void sample(const sim::Sample& sample, ClientChannel& channel) = 0;
  // A session event: the same JSON object a stream client receives ("state", "command",
  // "deleted"), at sim time `t`.
  virtual void event(const nlohmann::json& event, double t, ClientChannel& channel) = 0;
};

}  // namespace amsim::engine
