// Reading riser.v1.Case from protobuf text format, and `--set path.to.field=value` overrides.
// Parse errors carry the source's line and column, as protobuf's TextFormat reports them.
#pragma once

#include <string>
#include <vector>

#include "riser/v1/case.pb.h"

namespace riser::casespec {

// One problem found while reading a case: where (source:line:column) and what.
struct ParseError {
  std::string source;  // file name, or "--set" for an override
  int line = 0;        // 1-based; 0 when not applicable
  int column = 0;      // 1-based; 0 when not applicable
  std::string message;
  std::string ToString() const;  // "source:line:column: message"
};

struct ReadResult {
  riser::v1::Case value;
  std::vector<ParseError> errors;  // empty on success
  bool ok() const { return errors.empty(); }
};

// Parses text-format content; source names it in errors. Unknown fields are errors.
ReadResult ParseCaseText(const std::string& text, const std::string& source);

// Reads and parses a .textproto file; a missing or unreadable file is an error naming the path.
ReadResult ReadCaseFile(const std::string& path);

// Applies one override "a.b.c=value" to a scalar field (numbers, bools, enums by name or number,
// strings). Repeated message fields take an index: "probes[2].y_m=0.5". Returns the errors (empty
// on success); the column points into the override text.
std::vector<ParseError> ApplyOverride(riser::v1::Case& c, const std::string& assignment);

// Reads a file and applies the overrides in order; stops adding override errors after the first
// failed parse of the file (the overrides would have nothing to apply to).
ReadResult ReadCaseWithOverrides(const std::string& path,
                                 const std::vector<std::string>& overrides);

// The canonical text form (TextFormat, fields in number order): the form that is hashed and stored.
std::string CanonicalText(const riser::v1::Case& c);

}  // namespace riser::casespec

namespace riser::casespec {

// SHA-256 of CanonicalText(c), as 64 lower-case hex digits: the identity of a case in the store
// and in result files (the same case text always hashes the same, whatever its formatting).
std::string CaseSha256(const riser::v1::Case& c);

}  // namespace riser::casespec
