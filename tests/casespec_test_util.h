// Helpers for the case-spec tests: the example cases of cases/.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "casespec/case_file.h"

namespace riser::casespec::testing {

inline std::string CasePath(const std::string& name) {
  return std::string(RISER_SOURCE_DIR) + "/cases/" + name + ".textproto";
}

inline riser::v1::Case LoadExample(const std::string& name) {
  const auto r = ReadCaseFile(CasePath(name));
  EXPECT_TRUE(r.ok()) << name << ": " << (r.errors.empty() ? "" : r.errors[0].ToString());
  return r.value;
}

}  // namespace riser::casespec::testing
