// What GET /api/sessions lists and in which order: filters, a keyset cursor, an offset and
// a limit. The manager applies it to the live sessions in memory and a RunArchive to its
// runs (in SQL); both pick and order by the same rules, declared here, so the two halves
// merge into one listing.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace amsim::engine {

// Where a session stands in a listing: its sort key. Listings order by created_at, ties
// by id (byte order, as SQLite compares text), so every position is unique and a page
// stays the same while new sessions are created.
struct ListPosition {
  double created_at = 0.0;
  std::string id;
};

// States a session or archived run can be listed in (a filter names only these).
inline constexpr const char* kListedStates[] = {"running", "paused", "finished", "stopped",
                                                "diverged", "failed", "interrupted"};

struct SessionFilter {
  std::vector<std::string> states;  // any of these; empty: any state
  std::string controller;           // exactly; empty: any
  std::string scenario;             // scenario_name exactly; empty: any
  std::string text;                 // lower-case substring of the id or scenario_name; empty: any
  std::optional<bool> archived;     // only archived runs (true) or only live sessions (false)
};

struct SessionListQuery {
  SessionFilter filter;
  bool newest_first = false;
  std::optional<ListPosition> after;  // only what comes after this position in the order
  std::size_t offset = 0;             // then skip this many
  std::optional<std::size_t> limit;   // then at most this many; none: all
};

// The archive's half of a listing (RunArchive::listBriefs).
struct ArchivedBriefs {
  std::vector<nlohmann::json> briefs;  // in the query's order, after its cursor and offset, up to its limit
  std::uint64_t total = 0;             // runs matching the filter, wherever the cursor is
};

// Whether `a` comes before `b` in a listing of that order.
bool listedBefore(const ListPosition& a, const ListPosition& b, bool newest_first);
ListPosition listPosition(const nlohmann::json& brief);
// Whether a brief passes the filter's state, controller, scenario and text (not `archived`:
// which side a brief is on is the caller's).
bool passesFilter(const nlohmann::json& brief, const SessionFilter& filter);

// ASCII lower case, as SQLite's lower() does it, so both sides match text alike.
std::string lowerAscii(std::string text);

// The opaque next_cursor of a page, and back (nullopt for a string that is no cursor).
std::string encodeCursor(const ListPosition& position);
std::optional<ListPosition> decodeCursor(const std::string& cursor);

}  // namespace amsim::engine
