#include "audio/beat_file.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "base/error.h"

namespace dancelm {

std::vector<double> parse_beat_times(const std::string& text, const std::string& source) {
  std::vector<double> beats;
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    const auto start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const auto end = line.find_first_of(" \t\r,", start);
    const std::string field = line.substr(start, end == std::string::npos ? end : end - start);
    const std::string where = source + ": line " + std::to_string(number) + ": ";
    char* stop = nullptr;
    errno = 0;
    const double t = std::strtod(field.c_str(), &stop);
    if (field.empty() || *stop != '\0' || errno == ERANGE || !std::isfinite(t))
      throw Error(where + "'" + field.substr(0, 40) + "' is not a time in seconds");
    if (!beats.empty() && !(t > beats.back()))
      throw Error(where + "beat at " + field + " s does not come after the one before (" +
                  std::to_string(beats.back()) + " s)");
    if (beats.size() >= kMaxBeats)
      throw Error(where + "more than " + std::to_string(kMaxBeats) + " beats");
    beats.push_back(t);
  }
  return beats;
}

std::vector<double> read_beat_times(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(path + ": cannot open the file");
  std::ostringstream text;
  text << file.rdbuf();
  return parse_beat_times(text.str(), path);
}

}  // namespace dancelm
