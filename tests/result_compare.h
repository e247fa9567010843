// Whole result files compared bit for bit in tests, as `riser reproduce` compares them: every
// dataset and attribute except the wall-clock ones (store::ResultCompareOptions).
#pragma once

#include <iostream>
#include <string>

#include "store/h5_compare.h"

namespace riser::testing {

// 0 when the two files hold the same bits; 1 otherwise, with the first difference on stderr.
inline int CompareResults(const std::string& a, const std::string& b) {
  const store::H5Comparison c = store::CompareH5Files(a, b, store::ResultCompareOptions());
  if (c.identical()) return 0;
  std::cerr << c.mismatches.size()
            << " entries differ; the first: " << store::Describe(*c.first(), a, b) << "\n";
  return 1;
}

}  // namespace riser::testing
