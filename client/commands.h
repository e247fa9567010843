// Subcommands of the `riser` CLI. Each returns the process exit code:
// 0 done, 2 bad input (invalid case, bad flags), 3 server unavailable or failed.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace riser::client {

inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitFailed = 3;

// `riser validate CASE [--set k=v ...] [--json]`: lists every error and returns 2, or prints the
// resolved models and the derived quantities and returns 0.
int RunValidate(const std::string& case_path, const std::vector<std::string>& overrides, bool json,
                std::ostream& out, std::ostream& err);

}  // namespace riser::client
