#include "casespec/case_file.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cctype>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace riser::casespec {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

// Collects TextFormat's errors; protobuf reports 0-based lines and columns.
class Collector : public google::protobuf::io::ErrorCollector {
 public:
  Collector(std::string source, int column_offset)
      : source_(std::move(source)), column_offset_(column_offset) {}
  void AddError(int line, int column, const std::string& message) override {
    errors.push_back({source_, line + 1, column + 1 + column_offset_, message});
  }
  void AddWarning(int line, int column, const std::string& message) override {
    AddError(line, column, message);  // riser treats warnings (e.g. deprecated fields) as errors
  }
  std::vector<ParseError> errors;

 private:
  std::string source_;
  int column_offset_;
};

std::string FieldNames(const Descriptor* d) {
  std::string names;
  for (int k = 0; k < d->field_count(); ++k) {
    if (k) names += ", ";
    names += d->field(k)->name();
  }
  return names;
}

}  // namespace

std::string ParseError::ToString() const {
  std::ostringstream os;
  os << source;
  if (line > 0) os << ":" << line;
  if (column > 0) os << ":" << column;
  os << ": " << message;
  return os.str();
}

ReadResult ParseCaseText(const std::string& text, const std::string& source) {
  ReadResult r;
  Collector collector(source, 0);
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  parser.AllowUnknownField(false);
  if (!parser.ParseFromString(text, &r.value)) {
    r.errors = collector.errors;
    if (r.errors.empty()) r.errors.push_back({source, 0, 0, "could not parse the case"});
  }
  return r;
}

ReadResult ReadCaseFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ReadResult r;
    r.errors.push_back(
        {path, 0, 0, "cannot open the case file (does it exist and is it readable?)"});
    return r;
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  return ParseCaseText(buf.str(), path);
}

namespace {

std::vector<ParseError> ApplyOverrideInPlace(riser::v1::Case& c, const std::string& assignment) {
  const std::string src = "--set";
  auto fail = [&](int column, const std::string& msg) {
    return std::vector<ParseError>{{src, 1, column, "'" + assignment + "': " + msg}};
  };
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    return fail(1, "expected path.to.field=value");
  }
  const std::string path = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);

  Message* msg = &c;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    std::string part =
        path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const int column = static_cast<int>(start) + 1;
    int index = -1;
    const auto bracket = part.find('[');
    if (bracket != std::string::npos) {
      if (part.back() != ']') return fail(column, "malformed index in '" + part + "'");
      const std::string digits = part.substr(bracket + 1, part.size() - bracket - 2);
      if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) {
        return fail(column, "index in '" + part + "' must be a non-negative integer");
      }
      index = std::stoi(digits);
      part = part.substr(0, bracket);
    }
    const Descriptor* desc = msg->GetDescriptor();
    const FieldDescriptor* field = desc->FindFieldByName(part);
    if (field == nullptr) {
      return fail(column, desc->full_name() + " has no field '" + part +
                              "' (fields: " + FieldNames(desc) + ")");
    }
    const Reflection* refl = msg->GetReflection();
    const bool last = dot == std::string::npos;
    if (field->is_repeated()) {
      if (index < 0) {
        return fail(column, "'" + part + "' is repeated: give an index, e.g. " + part + "[0]");
      }
      const int size = refl->FieldSize(*msg, field);
      if (index >= size) {
        return fail(column, "index " + std::to_string(index) + " is past the end of '" + part +
                                "', which has " + std::to_string(size) + " entries");
      }
      if (field->cpp_type() != FieldDescriptor::CPPTYPE_MESSAGE || last) {
        return fail(column, "only fields inside repeated messages can be set");
      }
      msg = refl->MutableRepeatedMessage(msg, field, index);
    } else if (index >= 0) {
      return fail(column, "'" + part + "' is not repeated and takes no index");
    } else if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      if (last) {
        return fail(column, "'" + part + "' is a message; set one of its fields (" +
                                FieldNames(field->message_type()) + ")");
      }
      msg = refl->MutableMessage(msg, field);
    } else {
      if (!last) return fail(column, "'" + part + "' is a scalar and has no fields");
      // Parse "name: value" with TextFormat, so that the value obeys the same rules as in a file;
      // map the column of any error back into the override text.
      std::string text = field->name() + ": ";
      const int prefix = static_cast<int>(text.size());
      const bool quote = field->cpp_type() == FieldDescriptor::CPPTYPE_STRING &&
                         (value.empty() || (value.front() != '"' && value.front() != '\''));
      text += quote ? "\"" + value + "\"" : value;
      // The error column in `text` maps to column (eq + 2) + (col - prefix) in the assignment.
      Collector collector(src, static_cast<int>(eq) + 1 - prefix - (quote ? 1 : 0));
      google::protobuf::TextFormat::Parser parser;
      parser.RecordErrorsTo(&collector);
      parser.AllowUnknownField(false);
      // Merging into the leaf sets the field (a oneof member replaces its siblings).
      if (!parser.MergeFromString(text, msg)) {
        std::vector<ParseError> errs;
        for (auto e : collector.errors) {
          e.message = "'" + assignment + "': " + e.message;
          if (e.column < 1) e.column = static_cast<int>(eq) + 2;
          errs.push_back(e);
        }
        if (errs.empty()) errs = fail(static_cast<int>(eq) + 2, "bad value '" + value + "'");
        return errs;
      }
      return {};
    }
    start = dot + 1;
  }
}

}  // namespace

std::vector<ParseError> ApplyOverride(riser::v1::Case& c, const std::string& assignment) {
  // Work on a copy: walking the path creates sub-messages, and a failed override must leave the
  // case exactly as it was.
  riser::v1::Case copy = c;
  auto errors = ApplyOverrideInPlace(copy, assignment);
  if (errors.empty()) c = std::move(copy);
  return errors;
}

ReadResult ReadCaseWithOverrides(const std::string& path,
                                 const std::vector<std::string>& overrides) {
  ReadResult r = ReadCaseFile(path);
  if (!r.ok()) return r;
  for (const auto& o : overrides) {
    auto errs = ApplyOverride(r.value, o);
    r.errors.insert(r.errors.end(), errs.begin(), errs.end());
  }
  return r;
}

std::string CanonicalText(const riser::v1::Case& c) {
  std::string out;
  google::protobuf::TextFormat::Printer printer;
  printer.PrintToString(c, &out);
  return out;
}

}  // namespace riser::casespec

#include <openssl/evp.h>

namespace riser::casespec {

std::string CaseSha256(const riser::v1::Case& c) {
  const std::string text = CanonicalText(c);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_Digest(text.data(), text.size(), digest, &len, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256 of the case failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int k = 0; k < len; ++k) {
    hex += kHex[digest[k] >> 4];
    hex += kHex[digest[k] & 15];
  }
  return hex;
}

}  // namespace riser::casespec
