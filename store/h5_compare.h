// Two HDF5 files compared bit for bit, as h5diff compares them: every group, dataset and
// attribute of either file, by path. Used by `riser reproduce` (a re-run against the stored
// result) and by the tests that check the bits contract on whole result files.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace riser::store {

struct H5CompareOptions {
  // Attributes left out, as "OBJECT@NAME" ("/@wall_time_s").
  std::vector<std::string> skip_attributes;
  // Groups left out with everything under them ("/timings").
  std::vector<std::string> skip_groups;
};

// The comparison riser results are held to: every dataset and attribute except the wall-clock
// ones (root attribute wall_time_s, group /timings), which no two runs share.
H5CompareOptions ResultCompareOptions();

struct H5Mismatch {
  std::string entry;  // "/mean/eps_s" for a dataset or group, "/clusters/c@count" for an attribute
  bool is_dataset = false;
  std::string what;  // why they differ: "only in A", the shapes, the types, the values
  // For numeric values of the same shape: how many elements differ, the largest |a - b| and the
  // first element where it occurs (flat index), with both values.
  std::size_t elements_differing = 0;
  double largest_difference = 0;
  std::size_t largest_at = 0;
  double value_a = 0;
  double value_b = 0;
};

struct H5Comparison {
  std::size_t entries_compared = 0;    // groups, datasets and attributes present in both or one
  std::vector<H5Mismatch> mismatches;  // datasets first (by path), then groups and attributes
  bool identical() const { return mismatches.empty(); }
  // The first differing dataset, or the first mismatch when no dataset differs; null if none.
  const H5Mismatch* first() const { return mismatches.empty() ? nullptr : &mismatches.front(); }
};

// Throws H5Error when either file cannot be opened.
H5Comparison CompareH5Files(const std::string& path_a, const std::string& path_b,
                            const H5CompareOptions& options);

// One line: "ENTRY: WHAT; N of M elements differ, largest |a - b| = X at element K (A against B)".
std::string Describe(const H5Mismatch& m, const std::string& name_a, const std::string& name_b);

}  // namespace riser::store
