#include "analysis/signal_csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>

namespace riser::analysis {
namespace {

std::string Where(const std::string& source, int line, int column) {
  // Appended piecewise: GCC 12 gives a false -Wrestrict for ":" + std::to_string(...).
  std::string s = source;
  if (line > 0) {
    s += ':';
    s += std::to_string(line);
  }
  if (column > 0) {
    s += ':';
    s += std::to_string(column);
  }
  return s;
}

std::string_view Trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(
        Trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

}  // namespace

SignalCsvError::SignalCsvError(std::string source, int line, int column, const std::string& message)
    : std::runtime_error(Where(source, line, column) + ": " + message),
      source_(std::move(source)),
      line_(line),
      column_(column) {}

SignalTable ParseSignalCsv(const std::string& text, const std::string& source) {
  SignalTable table;
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  bool have_header = false;
  while (std::getline(in, raw)) {
    ++line_no;
    std::string_view line = raw;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (Trim(line).empty()) continue;
    const auto fields = SplitFields(line);
    if (!have_header) {
      std::set<std::string_view> seen;
      for (std::size_t c = 0; c < fields.size(); ++c) {
        const int col = static_cast<int>(c) + 1;
        if (fields[c].empty())
          throw SignalCsvError(source, line_no, col, "empty column name in the header");
        if (!seen.insert(fields[c]).second)
          throw SignalCsvError(source, line_no, col,
                               "duplicate column name '" + std::string(fields[c]) + "'");
        table.names.emplace_back(fields[c]);
      }
      table.columns.resize(fields.size());
      have_header = true;
      continue;
    }
    if (fields.size() != table.names.size())
      throw SignalCsvError(source, line_no, 0,
                           "row has " + std::to_string(fields.size()) +
                               " field(s), the header has " + std::to_string(table.names.size()));
    for (std::size_t c = 0; c < fields.size(); ++c) {
      const std::string_view f = fields[c];
      double v = 0;
      const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
      const bool ok = !f.empty() && ec == std::errc() && ptr == f.data() + f.size();
      if (!ok || !std::isfinite(v)) {
        throw SignalCsvError(source, line_no, static_cast<int>(c) + 1,
                             std::string(ok ? "non-finite number '" : "bad number '") +
                                 std::string(f) + "' in column '" + table.names[c] + "'");
      }
      table.columns[c].push_back(v);
    }
  }
  if (!have_header) throw SignalCsvError(source, 0, 0, "empty file: no header line of names");
  if (table.rows() == 0) throw SignalCsvError(source, 0, 0, "no data rows after the header line");
  return table;
}

SignalTable ReadSignalCsv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw SignalCsvError(path, 0, 0, "cannot open the file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw SignalCsvError(path, 0, 0, "read error");
  return ParseSignalCsv(ss.str(), path);
}

}  // namespace riser::analysis
