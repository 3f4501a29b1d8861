// A file of beat times (docs/FORMAT.md, "Beat times"): text, one beat per line, its time in
// seconds as the line's first field (fields separated by white space or a comma; the rest of
// the line is ignored, so Audacity's label tracks read as they are); blank lines and lines
// starting with '#' are skipped. Times increase strictly.
#pragma once
#include <string>
#include <vector>

namespace dancelm {

constexpr size_t kMaxBeats = 1000000;

// dancelm::Error naming the source and the line for a field that is not a finite number, a
// time that does not come after the one before, or more than kMaxBeats beats.
std::vector<double> parse_beat_times(const std::string& text, const std::string& source);
std::vector<double> read_beat_times(const std::string& path);

}  // namespace dancelm
