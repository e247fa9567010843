#include "client/format.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <ostream>
#include <sstream>
#include <utility>

namespace riser::client {
namespace v1 = riser::v1;

std::string ToJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.always_print_primitive_fields = true;
  o.preserve_proto_field_names = true;
  std::string s;
  const auto status = google::protobuf::util::MessageToJsonString(m, &s, o);
  if (!status.ok()) return "{}";
  return s;
}

std::string Num(double v, bool csv) {
  char buf[40];
  std::snprintf(buf, sizeof buf, csv ? "%.17g" : "%.6g", v);
  return buf;
}

std::string FormatTime(std::int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long r = std::lround(s);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", r / 3600, (r / 60) % 60, r % 60);
  return buf;
}

std::string StateName(v1::RunState s) { return v1::RunState_Name(s); }

bool Terminal(v1::RunState s) {
  return s == v1::SUCCEEDED || s == v1::FAILED || s == v1::CANCELLED;
}

double Fraction(const v1::Progress& p) {
  return p.end_time_s() > 0 ? std::clamp(p.sim_time_s() / p.end_time_s(), 0.0, 1.0) : 0.0;
}

std::string SweepText(const google::protobuf::RepeatedPtrField<v1::SweepValue>& sweep) {
  std::string s;
  for (const auto& v : sweep) s += (s.empty() ? "" : " ") + v.path() + "=" + v.value();
  return s.empty() ? "-" : s;
}

std::string Counts(const v1::Ensemble& e) {
  std::ostringstream o;
  o << "queued " << e.queued() << ", running " << e.running() << ", succeeded " << e.succeeded()
    << ", failed " << e.failed() << ", cancelled " << e.cancelled() << " of " << e.total();
  return o.str();
}

std::string CellOrDash(const std::string& text, bool csv) {
  return text.empty() ? (csv ? "" : "-") : text;
}

namespace {

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}

void PrintCsvLine(std::ostream& out, const std::vector<std::string>& row) {
  for (std::size_t k = 0; k < row.size(); ++k) out << (k ? "," : "") << CsvCell(row[k]);
  out << "\n";
}

// The cells of `row` each padded to its column's width plus two spaces, the last one unpadded.
void PrintTextLine(std::ostream& out, const std::vector<std::string>& row,
                   const std::vector<std::size_t>& width) {
  std::string s;
  for (std::size_t k = 0; k < row.size(); ++k) {
    s += row[k];
    if (k + 1 < row.size()) s += std::string(width[k] - row[k].size() + 2, ' ');
  }
  out << s << "\n";
}

}  // namespace

Table::Table(std::vector<std::string> header) : header_(std::move(header)) {}

void Table::Add(std::vector<std::string> row) { rows_.push_back(std::move(row)); }

void Table::Print(std::ostream& out, bool csv) const {
  if (csv) {
    PrintCsvLine(out, header_);
    for (const auto& r : rows_) PrintCsvLine(out, r);
    return;
  }
  std::vector<std::size_t> width(header_.size());
  for (std::size_t k = 0; k < header_.size(); ++k) width[k] = header_[k].size();
  for (const auto& r : rows_) {
    for (std::size_t k = 0; k < r.size() && k < width.size(); ++k) {
      width[k] = std::max(width[k], r[k].size());
    }
  }
  PrintTextLine(out, header_, width);
  for (const auto& r : rows_) PrintTextLine(out, r, width);
}

}  // namespace riser::client
