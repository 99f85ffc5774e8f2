#ifndef RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_REQUEST_SYNTAX_H_
#define RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_REQUEST_SYNTAX_H_

// The request grammar of the inventory API: resource names, item filters, page sizes and page tokens. Every
// parser returns INVALID_ARGUMENT with the offending part named.

#include <cstdint>
#include <optional>
#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"

namespace rackscan::inventory {

// Resource ids (warehouse and session): 1..63 characters of [A-Za-z0-9_-], starting with a letter or digit.
bool IsValidResourceId(absl::string_view id);

// "warehouses/{w}" -> w.
absl::StatusOr<std::string> ParseWarehouseName(absl::string_view name);

struct SessionName {
  std::string warehouse;
  std::string session_id;
  std::string Format() const;
};
// "warehouses/{w}/sessions/{s}".
absl::StatusOr<SessionName> ParseSessionName(absl::string_view name);

// One `key=value` match on a code: exact, or a prefix when the value ends in `*`.
struct CodeMatch {
  std::string value;  // without the `*`
  bool prefix = false;
};

// `key=value` terms joined by ` AND `; keys zone, rack, location (a trailing `*` matches a prefix) and
// min_confidence (a number in [0, 1]). Each key at most once. The empty filter matches everything.
struct ItemFilter {
  std::optional<CodeMatch> zone;
  std::optional<CodeMatch> rack;
  std::optional<CodeMatch> location;
  std::optional<double> min_confidence;
};
absl::StatusOr<ItemFilter> ParseItemFilter(absl::string_view filter);

// The smallest string greater than every string that starts with `prefix` (for range scans), or "" when
// there is none (then the scan is unbounded above).
std::string PrefixUpperBound(absl::string_view prefix);

inline constexpr int32_t kMaxPageSize = 1000;
// 0 -> default_size; 1..kMaxPageSize as is; anything else INVALID_ARGUMENT.
absl::StatusOr<int32_t> ResolvePageSize(int32_t page_size, int32_t default_size);

// Opaque page tokens: they carry the last key returned and a fingerprint of the query (its kind, scope and
// filter), so a token replayed against another query is refused.
std::string EncodePageToken(absl::string_view kind, absl::string_view scope, int64_t last_key);
// Where a page starts: after `last_key` when has_position, else at the beginning (the empty token).
struct PagePosition {
  bool has_position = false;
  int64_t last_key = 0;
};
absl::StatusOr<PagePosition> DecodePageToken(absl::string_view token, absl::string_view kind, absl::string_view scope);

}  // namespace rackscan::inventory

#endif  // RACKSCAN_SERVICES_INVENTORY_MAPPING_STORE_REQUEST_SYNTAX_H_
