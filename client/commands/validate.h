// `riser validate CASE [--set k=v ...] [--json]`: checks a case file.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "client/command.h"

namespace riser::client {

// Lists every error and returns 2, or prints the resolved models and the derived quantities and
// returns 0.
int RunValidate(const std::string& case_path, const std::vector<std::string>& overrides, bool json,
                std::ostream& out, std::ostream& err);

}  // namespace riser::client
