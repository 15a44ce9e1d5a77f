#include "server/net/foxglove_protocol.hpp"

#include "amsim/version.hpp"
#include "server/io/json_text.hpp"
#include "server/io/mcap_export.hpp"
#include "server/io/scenario_json.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace amsim::net {

using nlohmann::json;
namespace io_fg = io::foxglove;
using foxglove::Topic;

namespace {
constexpr int kInfo = 0, kError = 2;  // status levels: 0 info, 1 warning, 2 error

std::uint32_t idField(const json& o, const char* key) {
  if (!o.is_object() || !o.contains(key) || !o[key].is_number_unsigned() || o[key].get<std::uint64_t>() > 0xffffffffull)
    throw fieldError(key, std::string("\"") + key + "\" must be an unsigned 32-bit integer");
  return o[key].get<std::uint32_t>();
}

std::vector<std::string> namesOf(const json& request, const char* key) {
  std::vector<std::string> names;
  if (!request.contains(key)) return names;
  if (!request[key].is_array()) throw fieldError(key, std::string("\"") + key + "\" must be an array of names");
  for (const auto& n : request[key]) {
    if (!n.is_string()) throw fieldError(key, std::string("\"") + key + "\" must hold strings");
    names.push_back(n.get<std::string>());
  }
  return names;
}
}  // namespace

FoxgloveProtocol::FoxgloveProtocol(foxglove::ChannelRegistry& registry, engine::SessionManager& sessions,
                                   std::shared_ptr<engine::ClientChannel> channel, std::string bound_session,
                                   double hz)
    : registry_(registry), sessions_(sessions), channel_(std::move(channel)), bound_(std::move(bound_session)), hz_(hz) {}

FoxgloveProtocol::~FoxgloveProtocol() {
  for (auto& [id, o] : offered_) o.session->unsubscribe(channel_->id());
  if (recorded_) registry_.forget(bound_);
}

namespace {
std::uint32_t topicBit(Topic topic) { return 1u << static_cast<unsigned>(topic); }
}  // namespace

std::string FoxgloveProtocol::statusMessage(int level, const std::string& message, const std::string& id) {
  json s = {{"op", "status"}, {"level", level}, {"message", message}};
  if (!id.empty()) s["id"] = id;
  return io::toText(s);
}

void FoxgloveProtocol::onBinary(std::string_view) {
  channel_->pushEvent(std::make_shared<const std::string>(
      statusMessage(2, "this server does not offer clientPublish: binary messages are ignored")));
}

// Foxglove frames carry the server's channel id: they are written with this client's
// subscription id (skipping channels it has left), the payload shared, not copied. Foxglove
// frames say their opcode themselves (the protocol's first byte).
bool FoxgloveProtocol::outgoing(engine::OutgoingFrame&& popped, WsWrite& write) {
  engine::Frame frame = std::move(popped.frame);
  const std::string& f = *frame;
  if (!f.empty() && static_cast<unsigned char>(f[0]) == foxglove::kMessageData && f.size() >= foxglove::kMessageHeader) {
    std::uint32_t channel = 0;
    for (int i = 0; i < 4; ++i) channel |= static_cast<std::uint32_t>(static_cast<unsigned char>(f[1 + i])) << (8 * i);
    const auto subscription = subscriptionOf(channel);
    if (!subscription) return false;
    std::copy(f.begin(), f.begin() + foxglove::kMessageHeader, header_.begin());
    for (int i = 0; i < 4; ++i) header_[1 + i] = static_cast<char>((*subscription >> (8 * i)) & 0xff);
    write.frame = std::move(frame);
    write.binary = true;
    write.header = header_.data();
    write.header_size = header_.size();
    return true;
  }
  if (!f.empty() && static_cast<unsigned char>(f[0]) == foxglove::kTime) {
    write.frame = std::move(frame);
    write.binary = true;
  } else if (f.rfind("{\"type\":\"lost\"", 0) == 0) {
    // ClientChannel's loss notice, in this protocol's words.
    const std::uint64_t lost = channel_->lost();
    write.frame = std::make_shared<const std::string>(statusMessage(
        1, "Send buffer limit reached: " + std::to_string(lost) + " telemetry messages dropped so far",
        "amsim-send-buffer"));
    write.binary = false;
  } else {
    write.frame = std::move(frame);
    write.binary = false;
  }
  return true;
}

void FoxgloveProtocol::send(const json& message) {
  channel_->pushEvent(std::make_shared<const std::string>(io::toText(message)));
}

void FoxgloveProtocol::start() {
  json capabilities = {"parameters", "parametersSubscribe"};
  if (!bound_.empty()) capabilities.push_back("time");
  json info = {{"op", "serverInfo"},
               {"name", "amsim " + std::string(kVersion)},
               {"capabilities", capabilities},
               {"supportedEncodings", {"json"}},
               {"metadata", {{"version", std::string(kVersion)}}}};
  // A bound connection's sessionId is the session's: a new session or a replay (a new
  // session) makes Foxglove reset its state.
  if (!bound_.empty()) {
    info["sessionId"] = bound_;
    info["metadata"]["session"] = bound_;
  } else {
    info["sessionId"] = "amsim-" + std::to_string(channel_->id());
  }
  send(info);
  json channels = json::array();
  channels.push_back({{"id", foxglove::kTransformsChannel},
                      {"topic", io_fg::topicName(Topic::kTransforms, "")},
                      {"encoding", "json"},
                      {"schemaName", io_fg::schemaName(Topic::kTransforms)},
                      {"schema", io_fg::schemaText(Topic::kTransforms)},
                      {"schemaEncoding", "jsonschema"}});
  channels_[foxglove::kTransformsChannel] = {"", Topic::kTransforms};
  if (!bound_.empty()) {
    // A running or paused session streams; one that has ended (or exists only in the
    // archive: get() says kConflict) has nothing more to stream, so its record is replayed.
    try {
      bool ended = false;
      try {
        auto session = sessions_.get(bound_);
        if (engine::isTerminal(session->state())) ended = true;
        else offer(session, channels);
      } catch (const Error& e) {
        if (e.kind() != ErrorKind::kConflict) throw;
        ended = true;
      }
      if (ended) offerRecorded(channels);
    } catch (const Error& e) {
      channel_->pushEvent(std::make_shared<const std::string>(statusMessage(kError, e.what())));
    }
  } else {
    for (const auto& s : sessions_.live()) offer(s, channels);
  }
  send({{"op", "advertise"}, {"channels", std::move(channels)}});
}

void FoxgloveProtocol::offerRecorded(json& channels) {
  const json run = sessions_.describe(bound_);
  auto rec = std::make_unique<Recorded>(io::scenarioFromJson(run.at("scenario")));
  rec->frames = registry_.framesOf(bound_, rec->scenario);
  // Every Nth sample of the run's history, so that at most kMaxReplaySamples go out, and
  // the last one (where the run ended).
  engine::SampleQuery query;
  const double history_hz = run.value("history_hz", 0.0), t_end = run.value("t", 0.0);
  if (history_hz > 0.0 && t_end > 0.0)
    query.every = std::max<std::uint64_t>(
        1, static_cast<std::uint64_t>(std::ceil(t_end * history_hz / static_cast<double>(kMaxReplaySamples - 1))));
  io::SampleSet set = sessions_.samples(bound_, query);
  rec->samples = std::move(set.samples);
  if (query.every > 1 && !rec->samples.empty()) {
    engine::SampleQuery tail;
    tail.from = std::nextafter(rec->samples.back().t, std::numeric_limits<double>::infinity());
    io::SampleSet rest = sessions_.samples(bound_, tail);
    if (!rest.samples.empty()) rec->samples.push_back(rest.samples.back());
  }
  const double t0 = rec->samples.empty() ? 0.0 : rec->samples.front().t;
  const double t_last = rec->samples.empty() ? t0 : rec->samples.back().t;
  rec->events = io::runEvents(run, sessions_.commandLog(bound_)["commands"], t0, t_last);
  for (Topic topic : io_fg::kSessionTopics) {
    const std::uint32_t id = rec->frames->channelOf(topic);
    channels.push_back({{"id", id},
                        {"topic", io_fg::topicName(topic, bound_)},
                        {"encoding", "json"},
                        {"schemaName", io_fg::schemaName(topic)},
                        {"schema", io_fg::schemaText(topic, rec->frames->vehicle())},
                        {"schemaEncoding", "jsonschema"}});
    channels_[id] = {bound_, topic};
  }
  const std::string state = run.value("state", std::string("ended"));
  const std::size_t count = rec->samples.size();
  std::string message = "session " + bound_ + " has ended (" + state + " at t = " + io_fg::formatSimTime(t_end) +
                        " s): this is its recording, " + std::to_string(count) + " sample" + (count == 1 ? "" : "s");
  if (query.every > 1) message += " (1 in " + std::to_string(query.every) + " of its history)";
  message += " replayed on sim time from t = " + io_fg::formatSimTime(t0) +
             " s; every sample is in its MCAP export: GET /api/sessions/" + bound_ +
             "/export?format=mcap or amsim runs export " + bound_ + " --format mcap";
  channel_->pushEvent(std::make_shared<const std::string>(statusMessage(kInfo, message)));
  recorded_ = std::move(rec);
}

void FoxgloveProtocol::replayRecorded() {
  Recorded& r = *recorded_;
  r.pending = false;
  const auto has = [&](Topic topic) { return (r.topics & topicBit(topic)) != 0; };
  const auto push = [&](Topic topic, double t, const std::string& payload) {
    channel_->pushEvent(foxglove::messageFrame(r.frames->channelOf(topic), io_fg::simTimeNs(t), payload));
  };
  // Time goes first and back to the start: Foxglove stamps what follows with it, and a
  // clock going back is a seek, so the client drops what an earlier replay gave it.
  const auto clock = [&](double t) { channel_->pushEvent(foxglove::timeFrame(io_fg::simTimeNs(t))); };
  const double t0 = r.samples.empty() ? 0.0 : r.samples.front().t;
  clock(t0);
  const io_fg::Vehicle& vehicle = r.frames->vehicle();
  if (has(Topic::kScene)) push(Topic::kScene, t0, io_fg::scenePayload(vehicle, bound_, t0));
  if (has(Topic::kReferencePath)) push(Topic::kReferencePath, t0, io_fg::referencePathPayload(r.scenario, t0));
  std::size_t next_event = 0;
  const auto eventsUpTo = [&](double t) {
    for (; next_event < r.events.size() && r.events[next_event].first <= t; ++next_event) {
      const auto& [at, event] = r.events[next_event];
      if (has(Topic::kEvents)) push(Topic::kEvents, at, io_fg::logPayload(event, bound_, at));
    }
  };
  for (const sim::Sample& s : r.samples) {
    clock(s.t);
    eventsUpTo(s.t);
    if (has(Topic::kState)) push(Topic::kState, s.t, io_fg::statePayload(s, vehicle.coordinateNames()));
    if (has(Topic::kControl)) push(Topic::kControl, s.t, io_fg::controlPayload(s, vehicle.coordinateNames()));
    if (has(Topic::kTransforms)) push(Topic::kTransforms, s.t, io_fg::transformsPayload(vehicle, s, bound_));
  }
  if (next_event < r.events.size()) {
    clock(std::max(r.events.back().first, r.samples.empty() ? t0 : r.samples.back().t));
    eventsUpTo(std::numeric_limits<double>::infinity());
  }
}

void FoxgloveProtocol::refresh() {
  if (recorded_) {
    if (recorded_->pending) replayRecorded();
    return;
  }
  std::set<std::string> live;
  json added = json::array();
  if (!bound_.empty()) {
    for (const auto& s : sessions_.live())
      if (s->id() == bound_) live.insert(s->id());
  } else {
    for (const auto& s : sessions_.live()) {
      live.insert(s->id());
      if (!offered_.count(s->id())) offer(s, added);
    }
  }
  json removed = json::array();
  std::vector<std::string> gone;
  for (const auto& [id, o] : offered_)
    if (!live.count(id)) gone.push_back(id);
  for (const auto& id : gone) withdraw(id, removed);
  if (!added.empty()) send({{"op", "advertise"}, {"channels", std::move(added)}});
  if (!removed.empty()) send({{"op", "unadvertise"}, {"channelIds", std::move(removed)}});
}

void FoxgloveProtocol::offer(const std::shared_ptr<engine::Session>& session, json& channels) {
  auto frames = registry_.framesOf(session->id(), session->scenario());
  auto encoder = std::make_shared<foxglove::FoxgloveEncoder>(frames, session->id() == bound_,
                                                             io_fg::gainParameters(session->gains()));
  if (by_channel_.count(foxglove::kTransformsChannel)) encoder->setSubscribed(Topic::kTransforms, true);
  for (Topic topic : io_fg::kSessionTopics) {
    const std::uint32_t id = frames->channelOf(topic);
    channels.push_back({{"id", id},
                        {"topic", io_fg::topicName(topic, session->id())},
                        {"encoding", "json"},
                        {"schemaName", io_fg::schemaName(topic)},
                        {"schema", io_fg::schemaText(topic, frames->vehicle())},
                        {"schemaEncoding", "jsonschema"}});
    channels_[id] = {session->id(), topic};
  }
  const std::string prefix = io_fg::parameterPrefix(session->id());
  std::vector<std::string> watched;
  for (const auto& name : watched_parameters_)
    if (name.compare(0, prefix.size(), prefix) == 0) watched.push_back(name);
  if (!watched.empty()) encoder->watchParameters(watched, true);
  offered_[session->id()] = {session, encoder};
  session->subscribe(channel_, hz_, encoder);
}

void FoxgloveProtocol::withdraw(const std::string& id, json& channel_ids) {
  auto it = offered_.find(id);
  if (it == offered_.end()) return;
  it->second.session->unsubscribe(channel_->id());
  for (Topic topic : io_fg::kSessionTopics) {
    const std::uint32_t ch = it->second.encoder->frames().channelOf(topic);
    channel_ids.push_back(ch);
    channels_.erase(ch);
    if (auto sub = by_channel_.find(ch); sub != by_channel_.end()) {
      subscriptions_.erase(sub->second);
      by_channel_.erase(sub);
    }
  }
  offered_.erase(it);
  registry_.forget(id);
}

std::optional<std::uint32_t> FoxgloveProtocol::subscriptionOf(std::uint32_t channel_id) const {
  auto it = by_channel_.find(channel_id);
  if (it == by_channel_.end()) return std::nullopt;
  return it->second;
}

void FoxgloveProtocol::handle(std::string_view text) {
  std::string op;
  try {
    const json request = json::parse(text);
    if (!request.is_object() || !request.contains("op") || !request["op"].is_string())
      throw fieldError("op", "a message must be a JSON object with a string \"op\"");
    op = request["op"].get<std::string>();
    if (op == "subscribe") subscribe(request);
    else if (op == "unsubscribe") unsubscribe(request);
    else if (op == "getParameters") getParameters(request);
    else if (op == "setParameters") setParameters(request);
    else if (op == "subscribeParameterUpdates") watchParameters(request, true);
    else if (op == "unsubscribeParameterUpdates") watchParameters(request, false);
    else
      throw fieldError("op", "unsupported op '" + op +
                                  "' (this server offers subscribe, unsubscribe, getParameters, setParameters, "
                                  "subscribeParameterUpdates, unsubscribeParameterUpdates)");
  } catch (const json::exception& e) {
    channel_->pushEvent(std::make_shared<const std::string>(statusMessage(kError, std::string("malformed message: ") + e.what())));
  } catch (const std::exception& e) {
    channel_->pushEvent(std::make_shared<const std::string>(
        statusMessage(kError, (op.empty() ? std::string() : op + ": ") + e.what())));
  }
}

void FoxgloveProtocol::subscribe(const json& request) {
  if (!request.contains("subscriptions") || !request["subscriptions"].is_array())
    throw fieldError("subscriptions", "\"subscriptions\" must be an array of {id, channelId}");
  std::vector<std::string> problems;
  for (const auto& s : request["subscriptions"]) {
    try {
      const std::uint32_t sub = idField(s, "id");
      const std::uint32_t ch = idField(s, "channelId");
      if (subscriptions_.count(sub))
        throw fieldError("id", "subscription id " + std::to_string(sub) + " is already in use");
      if (!channels_.count(ch)) throw fieldError("channelId", "no channel " + std::to_string(ch) + " is advertised");
      if (by_channel_.count(ch))
        throw fieldError("channelId", "channel " + std::to_string(ch) + " is already subscribed");
      subscriptions_[sub] = ch;
      by_channel_[ch] = sub;
      subscribeTopic(ch, true);
    } catch (const Error& e) {
      problems.push_back(e.what());
    }
  }
  if (!problems.empty()) {
    std::string message = "subscribe: ";
    for (std::size_t i = 0; i < problems.size(); ++i) message += (i ? "; " : "") + problems[i];
    channel_->pushEvent(std::make_shared<const std::string>(statusMessage(kError, message)));
  }
}

void FoxgloveProtocol::unsubscribe(const json& request) {
  if (!request.contains("subscriptionIds") || !request["subscriptionIds"].is_array())
    throw fieldError("subscriptionIds", "\"subscriptionIds\" must be an array of subscription ids");
  for (const auto& v : request["subscriptionIds"]) {
    if (!v.is_number_unsigned()) throw fieldError("subscriptionIds", "subscription ids must be unsigned integers");
    auto it = subscriptions_.find(v.get<std::uint32_t>());
    if (it == subscriptions_.end()) continue;  // unknown or already gone with its channel
    const std::uint32_t ch = it->second;
    subscriptions_.erase(it);
    by_channel_.erase(ch);
    subscribeTopic(ch, false);
  }
}

void FoxgloveProtocol::subscribeTopic(std::uint32_t channel_id, bool on) {
  const ChannelRef ref = channels_.at(channel_id);
  if (recorded_) {
    if (on) recorded_->topics |= topicBit(ref.topic);
    else recorded_->topics &= ~topicBit(ref.topic);
    if (on) recorded_->pending = true;
    return;
  }
  if (ref.topic == Topic::kTransforms) {
    for (auto& [id, o] : offered_) o.encoder->setSubscribed(Topic::kTransforms, on);
    return;
  }
  Offered& o = offered_.at(ref.session);
  o.encoder->setSubscribed(ref.topic, on);
  if (!on) return;
  // One-shot topics: the whole message on subscribe, queued as an event (never dropped).
  const double t = o.session->simTime();
  // The session's state was announced when it was offered, before this subscription: a
  // late subscriber gets it first, as a stream client does on connect.
  if (ref.topic == Topic::kEvents)
    channel_->pushEvent(foxglove::messageFrame(channel_id, io_fg::simTimeNs(t),
                                               io_fg::logPayload(o.session->currentStateEvent(), ref.session, t)));
  if (ref.topic == Topic::kScene)
    channel_->pushEvent(foxglove::messageFrame(channel_id, io_fg::simTimeNs(t),
                                               io_fg::scenePayload(o.encoder->frames().vehicle(), ref.session, t)));
  if (ref.topic == Topic::kReferencePath)
    channel_->pushEvent(foxglove::messageFrame(channel_id, io_fg::simTimeNs(t),
                                               io_fg::referencePathPayload(o.session->scenario(), t)));
}

std::optional<std::pair<const FoxgloveProtocol::Offered*, std::string>> FoxgloveProtocol::parameterOf(
    const std::string& name) const {
  for (const auto& [id, o] : offered_) {
    const std::string prefix = io_fg::parameterPrefix(id);
    if (name.size() > prefix.size() && name.compare(0, prefix.size(), prefix) == 0)
      return std::make_pair(&o, name.substr(prefix.size()));
  }
  return std::nullopt;
}

json FoxgloveProtocol::parameterValues(const std::vector<std::string>& names) const {
  const std::set<std::string> wanted(names.begin(), names.end());
  json out = json::array();
  for (const auto& [id, o] : offered_) {
    const std::string prefix = io_fg::parameterPrefix(id);
    for (const auto& p : io_fg::gainParameters(o.session->gains())) {
      const std::string name = prefix + p.name;
      if (!wanted.empty() && !wanted.count(name)) continue;
      if (p.per_coordinate) out.push_back({{"name", name}, {"value", p.values}, {"type", "float64_array"}});
      else out.push_back({{"name", name}, {"value", p.values[0]}, {"type", "float64"}});
    }
  }
  return out;
}

void FoxgloveProtocol::getParameters(const json& request) {
  json reply = {{"op", "parameterValues"}, {"parameters", parameterValues(namesOf(request, "parameterNames"))}};
  if (request.contains("id")) reply["id"] = request["id"];
  send(reply);
}

void FoxgloveProtocol::setParameters(const json& request) {
  if (!request.contains("parameters") || !request["parameters"].is_array())
    throw fieldError("parameters", "\"parameters\" must be an array of {name, value}");
  // One gains patch per session, so a change of several gains is one command.
  std::map<const Offered*, json> patches;
  std::vector<std::string> names;
  for (const auto& p : request["parameters"]) {
    if (!p.is_object() || !p.contains("name") || !p["name"].is_string())
      throw fieldError("parameters", "every parameter needs a string \"name\"");
    const std::string name = p["name"].get<std::string>();
    const auto target = parameterOf(name);
    if (!target) throw fieldError(name, "parameter '" + name + "' is not a gain of an offered session", "not_found");
    if (!p.contains("value"))
      throw fieldError(name, "parameter '" + name + "' has no value (gains cannot be deleted)", "missing_field");
    const json& v = p["value"];
    const bool numbers = v.is_array() && std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); });
    if (!v.is_number() && !numbers)
      throw fieldError(name, "parameter '" + name + "' must be a number or an array of 8 numbers");
    patches[target->first][target->second] = v;
    names.push_back(name);
  }
  for (auto& [offered, patch] : patches) {
    try {
      const json command = offered->session->patchGains(patch);
      // When it takes effect, as PATCH /gains reports it (the command log has the same).
      std::string names_set;
      for (const auto& [key, value] : patch.items())
        names_set += (names_set.empty() ? "" : ", ") + io_fg::parameterPrefix(offered->session->id()) + key;
      channel_->pushEvent(std::make_shared<const std::string>(statusMessage(
          kInfo, "setParameters " + names_set + ": command " + std::to_string(command.value("seq", 0)) +
                     " takes effect at t = " + io_fg::formatSimTime(command.value("t", 0.0)) + " s")));
    } catch (const Error& e) {
      // The law names the gain in the path ("gains.k"); say which parameter that is (or,
      // for a session that refuses any change, which ones were asked for).
      std::string gain = e.path();
      if (gain.rfind("gains.", 0) == 0) gain = gain.substr(6);
      const auto dot = gain.find('.');
      if (dot != std::string::npos) gain = gain.substr(0, dot);
      std::string name;
      if (gain.empty() || gain == "gains") {
        for (const auto& [key, value] : patch.items())
          name += (name.empty() ? "" : ", ") + io_fg::parameterPrefix(offered->session->id()) + key;
      } else {
        name = io_fg::parameterPrefix(offered->session->id()) + gain;
      }
      // The message starts with its path ("gains.k: gain 'k' ..."): the parameter's name
      // already says which value it is.
      std::string what = e.what();
      if (!e.path().empty() && what.rfind(e.path() + ": ", 0) == 0) what.erase(0, e.path().size() + 2);
      channel_->pushEvent(std::make_shared<const std::string>(
          statusMessage(kError, "setParameters " + name + ": " + what + " (" + e.code() + ")")));
    }
  }
  if (request.contains("id"))
    send({{"op", "parameterValues"}, {"parameters", parameterValues(names)}, {"id", request["id"]}});
}

void FoxgloveProtocol::watchParameters(const json& request, bool on) {
  const auto names = namesOf(request, "parameterNames");
  for (const auto& n : names) {
    if (on) watched_parameters_.insert(n);
    else watched_parameters_.erase(n);
  }
  for (auto& [id, o] : offered_) o.encoder->watchParameters(names, on);
}

}  // namespace amsim::net
