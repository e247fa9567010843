// The names of runs and ensembles as the service shows them ("run-12", "ens-3"): one definition
// for the server, the queue's messages, the result files, the worker and the CLI. Header-only, so
// the CLI uses it without linking the store.
#pragma once

#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace riser::store {

inline constexpr std::string_view kRunPrefix = "run-";
inline constexpr std::string_view kEnsemblePrefix = "ens-";

inline std::string RunName(std::int64_t id) { return std::string(kRunPrefix) + std::to_string(id); }
inline std::string EnsembleName(std::int64_t id) {
  return std::string(kEnsemblePrefix) + std::to_string(id);
}

// "<prefix><n>" with n a decimal integer >= 1 and nothing else -> n; anything else -> nullopt.
inline std::optional<std::int64_t> ParseNumberedName(std::string_view text,
                                                     std::string_view prefix) {
  if (text.size() <= prefix.size() || text.substr(0, prefix.size()) != prefix) return std::nullopt;
  const char* b = text.data() + prefix.size();
  const char* e = text.data() + text.size();
  if (*b < '0' || *b > '9') return std::nullopt;  // from_chars would take a sign
  std::int64_t v = 0;
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e || v < 1) return std::nullopt;
  return v;
}
inline std::optional<std::int64_t> ParseRunName(std::string_view text) {
  return ParseNumberedName(text, kRunPrefix);
}
inline std::optional<std::int64_t> ParseEnsembleName(std::string_view text) {
  return ParseNumberedName(text, kEnsemblePrefix);
}

}  // namespace riser::store
