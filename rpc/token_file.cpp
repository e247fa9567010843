#include "rpc/token_file.h"

#include <fstream>
#include <sstream>

namespace riser::rpc {

namespace {
std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}
}  // namespace

std::vector<std::string> ReadTokenFile(const std::string& path, const std::string& flag) {
  std::ifstream in(path);
  if (!in) throw TokenFileError(flag + " " + path + ": cannot read the token file");
  std::vector<std::string> tokens;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (t.size() < 16) {
      throw TokenFileError(flag + " " + path + ":" + std::to_string(number) + ": token has " +
                           std::to_string(t.size()) +
                           " characters: must have at least 16 (short tokens can be guessed)");
    }
    for (const char c : t) {
      if (c < 0x21 || c > 0x7e) {
        throw TokenFileError(flag + " " + path + ":" + std::to_string(number) +
                             ": token contains a character outside printable ASCII "
                             "(tokens travel in an HTTP/2 header)");
      }
    }
    tokens.push_back(t);
  }
  if (tokens.empty()) throw TokenFileError(flag + " " + path + ": the file holds no token");
  return tokens;
}

std::string ReadFirstToken(const std::string& path, const std::string& flag) {
  return ReadTokenFile(path, flag).front();
}

}  // namespace riser::rpc
