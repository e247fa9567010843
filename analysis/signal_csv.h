// Reading probe signals from CSV: a header line of column names, then one row per sample time and
// one column per probe, e.g. a measured capacitance-probe record or a simulation's exported probes.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace riser::analysis {

// A table of equally sampled signals.
struct SignalTable {
  std::vector<std::string> names;            // column names from the header, in file order
  std::vector<std::vector<double>> columns;  // columns[c][i]: sample i of column c
  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
};

// A malformed file: where (source:line:column, 1-based; 0 = not applicable) and what.
class SignalCsvError : public std::runtime_error {
 public:
  SignalCsvError(std::string source, int line, int column, const std::string& message);
  const std::string& source() const { return source_; }
  int line() const { return line_; }      // 1-based line of the file; 0 if not applicable
  int column() const { return column_; }  // 1-based field (column) number; 0 if not applicable

 private:
  std::string source_;  // file name as given
  int line_;
  int column_;
};

// Parses CSV text. Fields are separated by commas; spaces and tabs around a field are ignored;
// CRLF line ends are accepted; blank lines are skipped. Every header name must be non-empty and
// unique; every data row must have as many fields as the header; every field must be a finite
// decimal number (std::from_chars syntax: "0.05", "-1e-3"; no "nan" or "inf"). At least one data
// row is required. Errors throw SignalCsvError with the line and the 1-based column number and
// name, e.g. "probe.csv:7:3: bad number 'x1' in column 'wall_y0.5'".
SignalTable ParseSignalCsv(const std::string& text, const std::string& source);

// Reads and parses a file; an unreadable file is a SignalCsvError naming the path.
SignalTable ReadSignalCsv(const std::string& path);

}  // namespace riser::analysis
