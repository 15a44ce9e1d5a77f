#include "server/net/foxglove_channels.hpp"

#include "server/io/json_text.hpp"

#include <cstring>

namespace amsim::net::foxglove {

namespace io_fg = io::foxglove;
using nlohmann::json;

namespace {
void putLe(std::string& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
std::uint32_t bit(Topic topic) { return 1u << static_cast<unsigned>(topic); }
}  // namespace

engine::Frame messageFrame(std::uint32_t channel, std::uint64_t ns, std::string_view payload) {
  std::string out;
  out.reserve(kMessageHeader + payload.size());
  out.push_back(static_cast<char>(kMessageData));
  putLe(out, channel, 4);
  putLe(out, ns, 8);
  out.append(payload);
  return std::make_shared<const std::string>(std::move(out));
}

engine::Frame timeFrame(std::uint64_t ns) {
  std::string out;
  out.push_back(static_cast<char>(kTime));
  putLe(out, ns, 8);
  return std::make_shared<const std::string>(std::move(out));
}

// --- SessionFrames -----------------------------------------------------------------------

SessionFrames::SessionFrames(std::string session_id, std::uint32_t first_channel, const sim::Scenario& scenario)
    : id_(std::move(session_id)), first_channel_(first_channel), vehicle_(scenario) {}

std::uint32_t SessionFrames::channelOf(Topic topic) const {
  if (topic == Topic::kTransforms) return kTransformsChannel;
  return first_channel_ + static_cast<std::uint32_t>(topic);
}

void SessionFrames::reset(const sim::Sample& s) {
  if (s.step == step_) return;
  step_ = s.step;
  state_.reset();
  control_.reset();
  transforms_.reset();
  time_.reset();
}

const engine::Frame& SessionFrames::state(const sim::Sample& s) {
  reset(s);
  if (!state_) state_ = messageFrame(channelOf(Topic::kState), io_fg::simTimeNs(s.t), io_fg::statePayload(s, vehicle_.coordinateNames()));
  return state_;
}

const engine::Frame& SessionFrames::control(const sim::Sample& s) {
  reset(s);
  if (!control_) control_ = messageFrame(channelOf(Topic::kControl), io_fg::simTimeNs(s.t), io_fg::controlPayload(s, vehicle_.coordinateNames()));
  return control_;
}

const engine::Frame& SessionFrames::transforms(const sim::Sample& s) {
  reset(s);
  if (!transforms_)
    transforms_ = messageFrame(kTransformsChannel, io_fg::simTimeNs(s.t), io_fg::transformsPayload(vehicle_, s, id_));
  return transforms_;
}

const engine::Frame& SessionFrames::time(const sim::Sample& s) {
  reset(s);
  if (!time_) time_ = timeFrame(io_fg::simTimeNs(s.t));
  return time_;
}

// --- ChannelRegistry ---------------------------------------------------------------------

std::shared_ptr<SessionFrames> ChannelRegistry::framesOf(const std::string& id, const sim::Scenario& scenario) {
  std::lock_guard lock(mutex_);
  auto& entry = sessions_[id];
  if (!entry) {
    entry = std::make_shared<SessionFrames>(id, next_channel_, scenario);
    next_channel_ += std::size(io_fg::kSessionTopics);
  }
  return entry;
}

void ChannelRegistry::forget(const std::string& id) {
  std::lock_guard lock(mutex_);
  sessions_.erase(id);
}

// --- FoxgloveEncoder ---------------------------------------------------------------------

FoxgloveEncoder::FoxgloveEncoder(std::shared_ptr<SessionFrames> frames, bool send_time,
                                 std::vector<io_fg::GainParameter> gain_shape)
    : frames_(std::move(frames)), send_time_(send_time), gain_shape_(std::move(gain_shape)) {}

void FoxgloveEncoder::setSubscribed(Topic topic, bool on) {
  if (on) topics_.fetch_or(bit(topic));
  else topics_.fetch_and(~bit(topic));
}

bool FoxgloveEncoder::subscribed(Topic topic) const { return (topics_.load() & bit(topic)) != 0; }

void FoxgloveEncoder::watchParameters(const std::vector<std::string>& names, bool on) {
  std::lock_guard lock(watch_mutex_);
  for (const auto& n : names) {
    if (on) watched_.insert(n);
    else watched_.erase(n);
  }
}

void FoxgloveEncoder::sample(const sim::Sample& s, engine::ClientChannel& channel) {
  // Time first, so a client's clock has reached the stamp of the messages that follow.
  if (send_time_) channel.pushTelemetry(frames_->time(s));
  const std::uint32_t topics = topics_.load(std::memory_order_relaxed);
  if (topics & bit(Topic::kState)) channel.pushTelemetry(frames_->state(s));
  if (topics & bit(Topic::kControl)) channel.pushTelemetry(frames_->control(s));
  if (topics & bit(Topic::kTransforms)) channel.pushTelemetry(frames_->transforms(s));
}

void FoxgloveEncoder::event(const json& event, double t, engine::ClientChannel& channel) {
  if (subscribed(Topic::kEvents))
    channel.pushEvent(messageFrame(frames_->channelOf(Topic::kEvents), io_fg::simTimeNs(t),
                                   io_fg::logPayload(event, frames_->sessionId(), t)));
  // An applied gains change (from any front end) reaches clients watching those gains.
  if (event.value("type", "") != "command") return;
  const json& command = event["command"];
  if (command.value("kind", "") != "gains" || command.value("status", "") != "applied" || !command.contains("gains"))
    return;
  const std::string prefix = io_fg::parameterPrefix(frames_->sessionId());
  json parameters = json::array();
  {
    std::lock_guard lock(watch_mutex_);
    if (watched_.empty()) return;
    for (const auto& shape : gain_shape_) {
      const std::string name = prefix + shape.name;
      if (!watched_.count(name) || !command["gains"].contains(shape.name)) continue;
      const json& v = command["gains"][shape.name];
      json value;
      if (shape.per_coordinate) value = v.is_array() ? v : json(std::vector<double>(shape.values.size(), v.get<double>()));
      else value = v;
      parameters.push_back({{"name", name}, {"value", value}, {"type", shape.per_coordinate ? "float64_array" : "float64"}});
    }
  }
  if (parameters.empty()) return;
  channel.pushEvent(std::make_shared<const std::string>(
      io::toText(json{{"op", "parameterValues"}, {"parameters", std::move(parameters)}})));
}

}  // namespace amsim::net::foxglove
