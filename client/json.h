// Small JSON helpers shared by the CLI's --json outputs.
#pragma once

#include <cstdio>
#include <string>

namespace riser::client {

// The characters of s escaped for a JSON string (quotes, backslashes, control characters).
inline std::string JsonEscape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", ch);
      o += buf;
    } else {
      o += ch;
    }
  }
  return o;
}

// s as a quoted JSON string.
inline std::string JsonString(const std::string& s) {
  std::string out(1, '"');  // built by appending: GCC 12 flags "\"" + std::string as -Wrestrict
  out += JsonEscape(s);
  out += '"';
  return out;
}

}  // namespace riser::client
