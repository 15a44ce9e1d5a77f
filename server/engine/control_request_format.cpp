#include "server/engine/control_request_format.hpp"

#include "server/io/comma_list.hpp"
#include "sim/core/error.hpp"

namespace amsim::engine {

namespace {

std::string knownFieldList() {
  std::string known;
  for (const RequestFieldInfo& f : kRequestFields) {
    if (!known.empty()) known += ", ";
    known += f.name;
  }
  return known;
}

bool isEnvelope(std::string_view name) { return name == "type" || name == "session" || name == "seq"; }

// The bit of one name, 0 for an envelope field; throws naming it when unknown.
std::uint32_t fieldBit(std::string_view name, const std::string& path) {
  for (std::size_t i = 0; i < kRequestFields.size(); ++i)
    if (name == kRequestFields[i].name) return 1u << i;
  if (isEnvelope(name)) return 0;
  throw fieldError(path, "unknown request field '" + std::string(name) + "' (the fields are " + knownFieldList() + ")",
                   "unknown_field");
}

}  // namespace

ControlEncoding controlEncodingFromName(std::string_view name, const std::string& path) {
  if (name == "json") return ControlEncoding::kJson;
  if (name == "binary") return ControlEncoding::kBinary;
  throw fieldError(path, "encoding must be json or binary, got '" + std::string(name) + "'", "invalid_value");
}

const char* controlEncodingName(ControlEncoding encoding) {
  return encoding == ControlEncoding::kBinary ? "binary" : "json";
}

std::uint32_t requestFieldMask(const std::vector<std::string>& names, const std::string& path, bool indexed_paths) {
  if (names.empty())
    throw fieldError(path, "fields names no field: list the request fields wanted (" + knownFieldList() + ")",
                     "invalid_value");
  std::uint32_t mask = 0;
  for (std::size_t i = 0; i < names.size(); ++i)
    mask |= fieldBit(names[i], indexed_paths ? path + "." + std::to_string(i) : path);
  return mask;
}

std::uint32_t requestFieldMaskFromList(std::string_view list, const std::string& path) {
  std::vector<std::string> names;
  if (!list.empty())
    for (const std::string_view name : io::splitCommaList(list)) {
      if (name.empty())
        throw fieldError(path, "fields has an empty name (a stray comma in '" + std::string(list) + "')", "invalid_value");
      names.emplace_back(name);
    }
  return requestFieldMask(names, path, false);
}

std::vector<std::string> requestFieldNames(std::uint32_t mask) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < kRequestFields.size(); ++i)
    if (mask & (1u << i)) names.emplace_back(kRequestFields[i].name);
  return names;
}

int requestDoubles(std::uint32_t mask, int coordinates) {
  int n = 0;
  for (std::size_t i = 0; i < kRequestFields.size(); ++i)
    if (mask & (1u << i)) n += fieldDoubles(kRequestFields[i], coordinates);
  return n;
}

}  // namespace amsim::engine
