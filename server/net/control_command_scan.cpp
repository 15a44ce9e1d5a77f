#include "server/net/control_command_scan.hpp"

#include <charconv>
#include <system_error>

namespace amsim::net {

namespace {

class Scanner {
 public:
  explicit Scanner(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  void skipWhitespace() {
    while (p_ != end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\n' || *p_ == '\r')) ++p_;
  }
  bool atEnd() const { return p_ == end_; }
  bool consume(char c) {
    if (p_ == end_ || *p_ != c) return false;
    ++p_;
    return true;
  }
  // A string without escapes (an escaped one is left to the full parse).
  std::optional<std::string_view> plainString() {
    if (!consume('"')) return std::nullopt;
    const char* start = p_;
    while (p_ != end_ && *p_ != '"') {
      if (*p_ == '\\' || static_cast<unsigned char>(*p_) < 0x20) return std::nullopt;
      ++p_;
    }
    if (p_ == end_) return std::nullopt;
    return std::string_view(start, static_cast<std::size_t>(p_++ - start));
  }
  // A JSON number token, by the grammar -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?.
  // `integer` tells whether it has neither fraction nor exponent.
  std::optional<std::string_view> numberToken(bool& integer) {
    const char* start = p_;
    consume('-');
    if (consume('0')) {
    } else if (p_ != end_ && *p_ >= '1' && *p_ <= '9') {
      skipDigits();
    } else {
      return std::nullopt;
    }
    integer = true;
    if (consume('.')) {
      integer = false;
      if (!skipDigits()) return std::nullopt;
    }
    if (p_ != end_ && (*p_ == 'e' || *p_ == 'E')) {
      ++p_;
      integer = false;
      if (!consume('+')) consume('-');
      if (!skipDigits()) return std::nullopt;
    }
    return std::string_view(start, static_cast<std::size_t>(p_ - start));
  }

 private:
  bool skipDigits() {
    const char* start = p_;
    while (p_ != end_ && *p_ >= '0' && *p_ <= '9') ++p_;
    return p_ != start;
  }

  const char* p_;
  const char* end_;
};

template <class T>
bool parseWhole(std::string_view token, T& out) {
  const auto r = std::from_chars(token.data(), token.data() + token.size(), out);
  return r.ec == std::errc() && r.ptr == token.data() + token.size();
}

// As nlohmann::json reads a number and get<double>() then gives it: an integer token as
// int64 (negative) or uint64, converted; one out of their range, or with a fraction or an
// exponent, as the correctly rounded double. False when that would not be finite (the full
// parse refuses such a number).
bool toDouble(std::string_view token, bool integer, double& out) {
  if (integer) {
    if (token[0] == '-') {
      std::int64_t i = 0;
      if (parseWhole(token, i)) {
        out = static_cast<double>(i);
        return true;
      }
    } else {
      std::uint64_t i = 0;
      if (parseWhole(token, i)) {
        out = static_cast<double>(i);
        return true;
      }
    }
  }
  return parseWhole(token, out);  // result_out_of_range (overflow, underflow to 0): not here
}

}  // namespace

std::optional<ScannedControlCommand> scanControlCommand(std::string_view text) noexcept {
  Scanner s(text);
  ScannedControlCommand command;
  bool have_op = false, have_seq = false, have_u = false;
  s.skipWhitespace();
  if (!s.consume('{')) return std::nullopt;
  for (bool first = true;; first = false) {
    s.skipWhitespace();
    if (!first) {
      if (s.consume('}')) break;
      if (!s.consume(',')) return std::nullopt;
      s.skipWhitespace();
    }
    const auto key = s.plainString();
    if (!key) return std::nullopt;
    s.skipWhitespace();
    if (!s.consume(':')) return std::nullopt;
    s.skipWhitespace();
    if (*key == "op" && !have_op) {
      const auto op = s.plainString();
      if (!op || *op != "control") return std::nullopt;
      have_op = true;
    } else if (*key == "seq" && !have_seq) {
      bool integer = false;
      const auto token = s.numberToken(integer);
      // Only a non-negative integer in range is the full parse's "number_unsigned".
      if (!token || !integer || (*token)[0] == '-' || !parseWhole(*token, command.seq)) return std::nullopt;
      have_seq = true;
    } else if (*key == "u" && !have_u) {
      if (!s.consume('[')) return std::nullopt;
      for (int i = 0;; ++i) {
        s.skipWhitespace();
        if (i) {
          if (s.consume(']')) break;
          if (!s.consume(',')) return std::nullopt;
          s.skipWhitespace();
        }
        // More than any vehicle has (or an empty u): the full parse says so.
        if (i == kMaxCoordinates) return std::nullopt;
        bool integer = false;
        const auto token = s.numberToken(integer);
        if (!token || !toDouble(*token, integer, command.u[i])) return std::nullopt;
        command.count = i + 1;
      }
      have_u = true;
    } else {
      return std::nullopt;  // another member, or one given twice
    }
  }
  s.skipWhitespace();
  if (!s.atEnd() || !have_op || !have_seq || !have_u) return std::nullopt;
  return command;
}

}  // namespace amsim::net
