#include "services/inventory_mapping/store/request_syntax.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace rackscan::inventory {
namespace {

constexpr size_t kMaxResourceIdLength = 63;
constexpr size_t kMaxFilterLength = 1024;
constexpr size_t kMaxFilterValueLength = 64;
constexpr char kPageTokenVersion[] = "p1";

// FNV-1a, 64 bit: stable across builds and processes, unlike std::hash.
uint64_t Fingerprint(absl::string_view text) {
  constexpr uint64_t kOffsetBasis = 14695981039346656037ull;
  constexpr uint64_t kPrime = 1099511628211ull;
  uint64_t hash = kOffsetBasis;
  for (unsigned char c : text) {
    hash ^= c;
    hash *= kPrime;
  }
  return hash;
}

bool IsCodeCharacter(char c) {
  return absl::ascii_isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
}

absl::StatusOr<CodeMatch> ParseCodeMatch(absl::string_view key, absl::string_view value, absl::string_view term) {
  CodeMatch match;
  if (absl::EndsWith(value, "*")) {
    match.prefix = true;
    value.remove_suffix(1);
  }
  if (value.size() > kMaxFilterValueLength) {
    return absl::InvalidArgumentError(absl::StrCat("filter term '", term, "': the value is longer than ",
                                                   kMaxFilterValueLength, " characters"));
  }
  if (value.empty() && !match.prefix) {
    return absl::InvalidArgumentError(absl::StrCat("filter term '", term, "': ", key, " needs a value"));
  }
  for (char c : value) {
    if (!IsCodeCharacter(c)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "filter term '", term, "': ", key,
          " values use only letters, digits, '-', '_' and '.', with an optional trailing '*' for a prefix"));
    }
  }
  match.value = std::string(value);
  return match;
}

}  // namespace

bool IsValidResourceId(absl::string_view id) {
  if (id.empty() || id.size() > kMaxResourceIdLength) return false;
  if (!absl::ascii_isalnum(static_cast<unsigned char>(id[0]))) return false;
  for (char c : id) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

absl::StatusOr<std::string> ParseWarehouseName(absl::string_view name) {
  const std::vector<absl::string_view> parts = absl::StrSplit(name, '/');
  if (parts.size() != 2 || parts[0] != "warehouses" || !IsValidResourceId(parts[1])) {
    return absl::InvalidArgumentError(absl::StrCat(
        "'", name, "' is not a warehouse name; expected warehouses/{warehouse} with an id of 1..63 characters "
        "[A-Za-z0-9_-]"));
  }
  return std::string(parts[1]);
}

std::string SessionName::Format() const { return absl::StrCat("warehouses/", warehouse, "/sessions/", session_id); }

absl::StatusOr<SessionName> ParseSessionName(absl::string_view name) {
  const std::vector<absl::string_view> parts = absl::StrSplit(name, '/');
  if (parts.size() != 4 || parts[0] != "warehouses" || parts[2] != "sessions" || !IsValidResourceId(parts[1]) ||
      !IsValidResourceId(parts[3])) {
    return absl::InvalidArgumentError(absl::StrCat(
        "'", name, "' is not a session name; expected warehouses/{warehouse}/sessions/{session} with ids of 1..63 "
        "characters [A-Za-z0-9_-]"));
  }
  return SessionName{std::string(parts[1]), std::string(parts[3])};
}

absl::StatusOr<ItemFilter> ParseItemFilter(absl::string_view filter) {
  ItemFilter result;
  if (filter.size() > kMaxFilterLength) {
    return absl::InvalidArgumentError(absl::StrCat("the filter is longer than ", kMaxFilterLength, " characters"));
  }
  if (absl::StripAsciiWhitespace(filter).empty()) return result;
  for (absl::string_view term : absl::StrSplit(filter, " AND ")) {
    const size_t equals = term.find('=');
    if (equals == absl::string_view::npos || equals == 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "filter term '", term, "' is not of the form key=value (terms are joined by ' AND ')"));
    }
    const absl::string_view key = term.substr(0, equals);
    const absl::string_view value = term.substr(equals + 1);
    if (key == "zone" || key == "rack" || key == "location") {
      std::optional<CodeMatch>& slot =
          key == "zone" ? result.zone : (key == "rack" ? result.rack : result.location);
      if (slot.has_value()) {
        return absl::InvalidArgumentError(absl::StrCat("filter key '", key, "' appears more than once"));
      }
      absl::StatusOr<CodeMatch> match = ParseCodeMatch(key, value, term);
      if (!match.ok()) return match.status();
      slot = *match;
    } else if (key == "min_confidence") {
      if (result.min_confidence.has_value()) {
        return absl::InvalidArgumentError("filter key 'min_confidence' appears more than once");
      }
      double confidence = 0.0;
      // Digits and one point only: SimpleAtod also takes white space, signs, exponents and hexadecimal.
      const bool plain_decimal = !value.empty() && value.find_first_not_of("0123456789.") == absl::string_view::npos &&
                                 std::count(value.begin(), value.end(), '.') <= 1;
      if (!plain_decimal || !absl::SimpleAtod(value, &confidence) || !std::isfinite(confidence) || confidence < 0.0 ||
          confidence > 1.0) {
        return absl::InvalidArgumentError(
            absl::StrCat("filter term '", term, "': min_confidence must be a number in [0, 1]"));
      }
      result.min_confidence = confidence;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown filter key '", key, "' in '", term, "'; the keys are zone, rack, location and min_confidence"));
    }
  }
  return result;
}

std::string PrefixUpperBound(absl::string_view prefix) {
  std::string bound(prefix);
  while (!bound.empty()) {
    unsigned char last = static_cast<unsigned char>(bound.back());
    if (last < 0xff) {
      bound.back() = static_cast<char>(last + 1);
      return bound;
    }
    bound.pop_back();
  }
  return bound;
}

absl::StatusOr<int32_t> ResolvePageSize(int32_t page_size, int32_t default_size) {
  if (page_size == 0) return default_size;
  if (page_size < 0 || page_size > kMaxPageSize) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size ", page_size, " is out of range; use 1..", kMaxPageSize, " (0 means the default ",
                     default_size, ")"));
  }
  return page_size;
}

std::string EncodePageToken(absl::string_view kind, absl::string_view scope, int64_t last_key) {
  const std::string fingerprint = absl::StrCat(Fingerprint(absl::StrCat(kind, "\n", scope)));
  return absl::WebSafeBase64Escape(absl::StrCat(kPageTokenVersion, ":", fingerprint, ":", last_key));
}

absl::StatusOr<PagePosition> DecodePageToken(absl::string_view token, absl::string_view kind, absl::string_view scope) {
  PagePosition position;
  if (token.empty()) return position;
  const absl::Status invalid = absl::InvalidArgumentError(
      "page_token is not valid for this request: pass back the next_page_token of the same request unchanged "
      "(same parent or session and the same filter)");
  std::string decoded;
  if (token.size() > 256 || !absl::WebSafeBase64Unescape(token, &decoded)) return invalid;
  const std::vector<absl::string_view> parts = absl::StrSplit(decoded, ':');
  if (parts.size() != 3 || parts[0] != kPageTokenVersion ||
      parts[1] != absl::StrCat(Fingerprint(absl::StrCat(kind, "\n", scope)))) {
    return invalid;
  }
  if (!absl::SimpleAtoi(parts[2], &position.last_key)) return invalid;
  position.has_position = true;
  return position;
}

}  // namespace rackscan::inventory
