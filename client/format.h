// Output helpers of the service commands: protobuf JSON (--json), numbers, times and durations
// for tables, and the aligned text / CSV (--csv) table.
#pragma once

#include <google/protobuf/message.h>

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "riser/v1/service.pb.h"

namespace riser::client {

// `m` as protobuf JSON with every primitive field and the proto field names; "{}" if it fails.
std::string ToJson(const google::protobuf::Message& m);

// A number for a table: 6 significant digits, or every digit needed to read it back for CSV.
std::string Num(double v, bool csv);

// Local time "YYYY-MM-DD HH:MM:SS", or "-" for 0 (not set).
std::string FormatTime(std::int64_t unix_ms);

// "H:MM:SS", or "?" for a negative or non-finite duration.
std::string FormatDuration(double s);

std::string StateName(riser::v1::RunState s);

// SUCCEEDED, FAILED or CANCELLED: the run will not change again.
bool Terminal(riser::v1::RunState s);

// Simulated time over end time, clamped to [0, 1]; 0 without an end time.
double Fraction(const riser::v1::Progress& p);

// "path=value path=value", or "-" for no sweep.
std::string SweepText(const google::protobuf::RepeatedPtrField<riser::v1::SweepValue>& sweep);

// "queued q, running r, succeeded s, failed f, cancelled c of n".
std::string Counts(const riser::v1::Ensemble& e);

// A table cell: `text`, or for an empty one "-" in the text table and nothing in CSV.
std::string CellOrDash(const std::string& text, bool csv);

// Rows of strings printed aligned (text) or as CSV.
class Table {
 public:
  explicit Table(std::vector<std::string> header);
  void Add(std::vector<std::string> row);
  bool empty() const { return rows_.empty(); }
  void Print(std::ostream& out, bool csv) const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

}  // namespace riser::client
