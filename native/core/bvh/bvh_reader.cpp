// BVH reader. The text is untrusted: every count is checked against what the file can
// hold before anything is allocated, and every problem names the file, the line and what
// was expected, so a truncated download or a hand-edited file never crashes the caller.
#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "base/error.h"
#include "bvh/bvh_reader.h"

namespace dancelm {
namespace {

// Resource limits, checked as soon as the counts are read, before anything is allocated for
// them (each parsed pose takes 96 bytes: a translation and a rotation matrix).
constexpr int kMaxJoints = 10000;     // real rigs have a few hundred at most
constexpr long kMaxFrames = 1000000;  // 2.3 hours at 120 fps, 9.3 hours at 30 fps
constexpr long kMaxPoses = 10000000;  // frames x joints: about 1 GB of poses, e.g. 100
                                      // joints x 100,000 frames (55 minutes at 30 fps)
constexpr double kPi = 3.14159265358979323846;

// Throws "<source>:<line>: " followed by the parts: the one form of every error of the
// reader.
template <typename... Parts>
[[noreturn]] void fail_at(const std::string& source, long line, const Parts&... parts) {
  std::ostringstream message;
  message << source << ":" << line << ": ";
  (message << ... << parts);
  throw Error(message.str());
}

// Splits the text into whitespace-separated words, keeping the line of each. Spaces, tabs,
// CR and LF all separate words, so CRLF files and tab-indented files read the same.
class Cursor {
 public:
  Cursor(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  // Next word, or an empty string at the end of the text.
  std::string next() {
    skip_space();
    size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    word_line_ = line_;
    return text_.substr(start, pos_ - start);
  }
  std::string peek() {
    size_t pos = pos_;
    int line = line_;
    std::string word = next();
    pos_ = pos;
    line_ = line;
    return word;
  }
  // Throws "<source>:<line>: expected <what>, found '<word>'".
  [[noreturn]] void fail(const std::string& what, const std::string& found) const {
    fail_at(source_, word_line_, "expected ", what, ", found ",
            found.empty() ? std::string("end of file") : "'" + found + "'");
  }
  void expect(const std::string& word, const std::string& what) {
    std::string found = next();
    if (found != word) fail(what, found);
  }
  double number(const std::string& what) {
    std::string word = next();
    double value = 0.0;
    if (!parse_number(word, &value)) fail(what, word);
    return value;
  }
  long integer(const std::string& what) {
    std::string word = next();
    long value = 0;
    const char* begin = word.data();
    const char* end = word.data() + word.size();
    auto result = std::from_chars(begin, end, value);
    if (word.empty() || result.ec != std::errc() || result.ptr != end) fail(what, word);
    return value;
  }
  // Line of the last word returned.
  int line() const { return word_line_; }
  size_t position() const { return pos_; }
  size_t remaining() const { return text_.size() - pos_; }
  const std::string& text() const { return text_; }
  const std::string& source() const { return source_; }
  int current_line() const { return line_; }
  // Back to a position and line taken before (position(), current_line()).
  void rewind(size_t position, int line) {
    pos_ = position;
    line_ = line;
  }

  // A finite decimal number, optionally signed, with optional exponent (1e-5, 2.5E+03).
  static bool parse_number(const std::string& word, double* value) {
    const char* begin = word.data();
    const char* end = word.data() + word.size();
    if (begin != end && *begin == '+') ++begin;
    if (begin == end) return false;
    auto result = std::from_chars(begin, end, *value, std::chars_format::general);
    return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
  }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
  }
  void skip_space() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  const std::string& text_;
  const std::string& source_;
  size_t pos_ = 0;
  int line_ = 1;
  int word_line_ = 1;
};

bool channel_from_name(const std::string& name, BvhChannel* channel) {
  static const std::pair<const char*, BvhChannel> kNames[] = {
      {"Xposition", BvhChannel::Xposition}, {"Yposition", BvhChannel::Yposition},
      {"Zposition", BvhChannel::Zposition}, {"Xrotation", BvhChannel::Xrotation},
      {"Yrotation", BvhChannel::Yrotation}, {"Zrotation", BvhChannel::Zrotation}};
  for (const auto& entry : kNames) {
    if (name == entry.first) {
      *channel = entry.second;
      return true;
    }
  }
  return false;
}

Vec3 read_offset(Cursor& cursor, const std::string& joint) {
  cursor.expect("OFFSET", "OFFSET of joint '" + joint + "'");
  Vec3 offset;
  for (int axis = 0; axis < 3; ++axis)
    offset[axis] = cursor.number("OFFSET value " + std::to_string(axis + 1) + " of 3 of joint '" +
                                 joint + "' (a finite number)");
  return offset;
}

std::vector<BvhChannel> read_channels(Cursor& cursor, const std::string& joint) {
  cursor.expect("CHANNELS", "CHANNELS of joint '" + joint + "'");
  long count = cursor.integer("a channel count (0 to 6) for joint '" + joint + "'");
  if (count < 0 || count > 6)
    cursor.fail("a channel count from 0 to 6 for joint '" + joint + "'", std::to_string(count));
  std::vector<BvhChannel> channels;
  for (long i = 0; i < count; ++i) {
    std::string word = cursor.next();
    BvhChannel channel;
    if (!channel_from_name(word, &channel))
      cursor.fail("channel " + std::to_string(i + 1) + " of " + std::to_string(count) +
                      " of joint '" + joint +
                      "' (Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)",
                  word);
    for (BvhChannel seen : channels)
      if (seen == channel) cursor.fail("each channel once in joint '" + joint + "'", word);
    channels.push_back(channel);
  }
  return channels;
}

void read_hierarchy(Cursor& cursor, Bvh* bvh) {
  cursor.expect("HIERARCHY", "the word HIERARCHY at the start of a BVH file");
  cursor.expect("ROOT", "ROOT");
  // Iterative descent (a stack of open joints), so a deeply nested file cannot exhaust the
  // call stack.
  struct Open {
    int joint;
    bool is_end_site;
  };
  std::vector<Open> open;
  auto begin_joint = [&](int parent) {
    std::string name = cursor.next();
    if (name.empty() || name == "{" || name == "}") cursor.fail("a joint name", name);
    // Exporters write names with spaces ("Bip01 L Thigh"): the name is every word up to the
    // '{' on the joint's line.
    const int name_line = cursor.line();
    while (true) {
      const size_t at = cursor.position();
      const int line = cursor.current_line();
      const std::string word = cursor.peek();
      if (word.empty() || word == "{" || word == "}") break;
      // peek leaves the cursor; the word's line tells whether it still belongs to the name.
      cursor.next();
      if (cursor.line() != name_line) {
        cursor.rewind(at, line);
        break;
      }
      name += " " + word;
    }
    if (bvh->skeleton.find(name) >= 0) cursor.fail("a joint name not used before", name);
    if (bvh->skeleton.size() >= kMaxJoints)
      cursor.fail("at most " + std::to_string(kMaxJoints) + " joints", name);
    cursor.expect("{", "'{' after joint '" + name + "'");
    bvh->skeleton.names.push_back(name);
    bvh->skeleton.parents.push_back(parent);
    bvh->skeleton.offsets.push_back(read_offset(cursor, name));
    bvh->channels.push_back(read_channels(cursor, name));
    bvh->end_sites.emplace_back();
    open.push_back({bvh->skeleton.size() - 1, false});
  };
  begin_joint(-1);
  while (!open.empty()) {
    std::string word = cursor.next();
    const Open top = open.back();
    const std::string& owner = bvh->skeleton.names[top.joint];
    if (word == "}") {
      open.pop_back();
    } else if (top.is_end_site) {
      cursor.fail("'}' closing the End Site of joint '" + owner + "'", word);
    } else if (word == "JOINT") {
      begin_joint(top.joint);
    } else if (word == "End") {
      cursor.expect("Site", "'Site' after 'End' in joint '" + owner + "'");
      cursor.expect("{", "'{' after End Site of joint '" + owner + "'");
      bvh->end_sites[top.joint].push_back(read_offset(cursor, owner + "' End Site '"));
      open.push_back({top.joint, true});
    } else {
      cursor.fail("JOINT, End Site or '}' inside joint '" + owner + "'", word);
    }
  }
}

// Rotation of one joint at one frame: the rotation channels in the order listed.
Mat3 channel_rotation(const std::vector<BvhChannel>& channels, const double* values) {
  Mat3 rotation = Mat3::Identity();
  for (size_t c = 0; c < channels.size(); ++c) {
    Vec3 axis;
    switch (channels[c]) {
      case BvhChannel::Xrotation:
        axis = Vec3::UnitX();
        break;
      case BvhChannel::Yrotation:
        axis = Vec3::UnitY();
        break;
      case BvhChannel::Zrotation:
        axis = Vec3::UnitZ();
        break;
      default:
        continue;
    }
    rotation = rotation * Eigen::AngleAxisd(values[c] * kPi / 180.0, axis).toRotationMatrix();
  }
  return rotation;
}

// "Frames: N" (also accepted: "Frames : N"), the count checked against the reader's limits
// for a file of `joints` joints.
long read_frame_count(Cursor& cursor, int joints) {
  std::string word = cursor.next();
  if (word == "Frames")
    cursor.expect(":", "':' after 'Frames'");
  else if (word != "Frames:")
    cursor.fail("'Frames:'", word);
  const long frames = cursor.integer("a frame count after 'Frames:'");
  if (frames < 0) cursor.fail("a frame count of 0 or more", std::to_string(frames));
  if (frames > kMaxFrames)
    fail_at(cursor.source(), cursor.line(), "'Frames: ", frames, "' is more than the ", kMaxFrames,
            " frames dancelm reads from one file (2.3 hours at 120 fps); cut the take into parts");
  if (frames * joints > kMaxPoses)
    fail_at(cursor.source(), cursor.line(), "'Frames: ", frames, "' of ", joints, " joints makes ",
            frames * joints, " poses, more than the ", kMaxPoses,
            " (frames x joints) dancelm reads from one file; cut the take into parts");
  return frames;
}

// "Frame Time: T" (also accepted: "Frame Time : T"), seconds per frame.
double read_frame_time(Cursor& cursor) {
  cursor.expect("Frame", "'Frame Time:'");
  const std::string word = cursor.next();
  if (word == "Time")
    cursor.expect(":", "':' after 'Frame Time'");
  else if (word != "Time:")
    cursor.fail("'Frame Time:'", "Frame " + word);
  const double frame_time = cursor.number("a frame time in seconds after 'Frame Time:'");
  if (!(frame_time > 0.0)) cursor.fail("a positive frame time", std::to_string(frame_time));
  return frame_time;
}

// Refuses a frame count that the rest of the file cannot hold, before anything is allocated
// for it: each value takes at least two characters ("0 "), and a frame without values at
// least its line break.
void check_rest_holds(const Cursor& cursor, long frames, size_t values_per_frame) {
  const size_t needed = static_cast<size_t>(frames) * values_per_frame;
  if (needed > cursor.remaining() / 2 + values_per_frame)
    fail_at(cursor.source(), cursor.line(), "the file is truncated: 'Frames: ", frames, "' needs ",
            needed, " values (", values_per_frame,
            " per frame), more than the rest of the file can hold");
  if (values_per_frame == 0 && static_cast<size_t>(frames) > cursor.remaining() + 1)
    fail_at(cursor.source(), cursor.line(), "the file is truncated: 'Frames: ", frames,
            "' needs a line per frame, more than the rest of the file holds");
}

// Where a frame line is: the file, its line, the frame it would be, and how many frames and
// values per frame the header promised.
struct FrameLine {
  const std::string& source;
  int line;
  long frame;
  long frames;
  size_t values_per_frame;
};

// The values of the text from `pos` to `eol` (one line) into `values`; returns how many
// there were (0: a blank line). More data than the header promised, or a value that is not a
// finite number, is an error at the line.
size_t read_frame_values(const std::string& text, size_t pos, size_t eol, const FrameLine& at,
                         double* values) {
  size_t count = 0;
  size_t p = pos;
  while (p < eol) {
    while (p < eol && (text[p] == ' ' || text[p] == '\t' || text[p] == '\r')) ++p;
    if (p >= eol) break;
    const size_t start = p;
    while (p < eol && text[p] != ' ' && text[p] != '\t' && text[p] != '\r') ++p;
    const std::string token = text.substr(start, p - start);
    if (at.frame >= at.frames)
      fail_at(at.source, at.line, "expected end of file after ", at.frames,
              " frames (as 'Frames:' says), found more data '", token, "'");
    if (count >= at.values_per_frame)
      fail_at(at.source, at.line, "expected ", at.values_per_frame, " values in frame ", at.frame,
              ", found more");
    if (!Cursor::parse_number(token, &values[count]))
      fail_at(at.source, at.line, "expected a finite number as value ", count + 1, " of frame ",
              at.frame, ", found '", token, "'");
    ++count;
  }
  return count;
}

// One frame's values distributed over the joints: each joint's translation (its offset plus
// its position channels) and rotation (its rotation channels in the order listed).
void set_frame(Bvh* bvh, long frame, const double* values) {
  const int joints = bvh->joints();
  const double* v = values;
  for (int j = 0; j < joints; ++j) {
    const auto& channels = bvh->channels[j];
    Vec3 translation = bvh->skeleton.offsets[j];
    for (size_t c = 0; c < channels.size(); ++c) {
      switch (channels[c]) {
        case BvhChannel::Xposition:
          translation.x() += v[c];
          break;
        case BvhChannel::Yposition:
          translation.y() += v[c];
          break;
        case BvhChannel::Zposition:
          translation.z() += v[c];
          break;
        default:
          break;
      }
    }
    bvh->translations[static_cast<size_t>(frame) * joints + j] = translation;
    bvh->rotations[static_cast<size_t>(frame) * joints + j] = channel_rotation(channels, v);
    v += channels.size();
  }
}

// The frame lines after the header, read line by line so that a short or long frame is
// reported at its own line.
void read_frames(Cursor& cursor, long frames, size_t values_per_frame, Bvh* bvh) {
  const std::string& text = cursor.text();
  size_t pos = cursor.position();
  FrameLine at{cursor.source(), cursor.current_line(), 0, frames, values_per_frame};
  std::vector<double> values(values_per_frame);
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const size_t count = read_frame_values(text, pos, eol, at, values.data());
    if (count > 0) {  // not a blank line
      if (count != values_per_frame)
        fail_at(at.source, at.line, "expected ", values_per_frame, " values in frame ", at.frame,
                ", found ", count);
      set_frame(bvh, at.frame, values.data());
      ++at.frame;
    }
    pos = eol + 1;
    ++at.line;
  }
  // A file without channels has empty frame lines; they cannot be counted, so accept it.
  if (at.frame < frames && values_per_frame > 0)
    fail_at(at.source, at.line - 1, "the file is truncated: expected ", frames,
            " frames (as 'Frames:' says), found ", at.frame);
  if (values_per_frame == 0) {
    const int joints = bvh->joints();
    for (long t = 0; t < frames; ++t)
      for (int j = 0; j < joints; ++j) {
        bvh->translations[static_cast<size_t>(t) * joints + j] = bvh->skeleton.offsets[j];
        bvh->rotations[static_cast<size_t>(t) * joints + j] = Mat3::Identity();
      }
  }
}

// The MOTION section: its header (frame count, frame time), checked before anything is
// allocated, then the frames.
void read_motion(Cursor& cursor, Bvh* bvh) {
  cursor.expect("MOTION", "MOTION after the hierarchy");
  const long frames = read_frame_count(cursor, bvh->joints());
  const double frame_time = read_frame_time(cursor);
  size_t values_per_frame = 0;
  for (const auto& channels : bvh->channels) values_per_frame += channels.size();
  check_rest_holds(cursor, frames, values_per_frame);

  bvh->frame_time = frame_time;
  bvh->frames = static_cast<int>(frames);
  bvh->translations.resize(static_cast<size_t>(frames) * bvh->joints());
  bvh->rotations.resize(static_cast<size_t>(frames) * bvh->joints());
  read_frames(cursor, frames, values_per_frame, bvh);
}

}  // namespace

Bvh parse_bvh(const std::string& text, const std::string& source) {
  Bvh bvh;
  bvh.source = source;
  Cursor cursor(text, source);
  read_hierarchy(cursor, &bvh);
  read_motion(cursor, &bvh);
  bvh.skeleton.validate(source);
  return bvh;
}

Bvh read_bvh(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw Error(path + ": cannot open the BVH file for reading");
  std::ostringstream content;
  content << file.rdbuf();
  if (file.bad()) throw Error(path + ": error while reading the BVH file");
  return parse_bvh(content.str(), path);
}

WorldPose bvh_world_pose(const Bvh& bvh, int frame) {
  if (frame < 0 || frame >= bvh.frames)
    throw Error(bvh.source + ": frame " + std::to_string(frame) + " out of range (file has " +
                std::to_string(bvh.frames) + " frames)");
  const int joints = bvh.joints();
  WorldPose pose;
  pose.rotations.resize(joints);
  pose.positions.resize(joints);
  for (int j = 0; j < joints; ++j) {
    const int parent = bvh.skeleton.parents[j];
    if (parent < 0) {
      pose.positions[j] = bvh.translation(frame, j);
      pose.rotations[j] = bvh.rotation(frame, j);
    } else {
      pose.positions[j] =
          pose.positions[parent] + pose.rotations[parent] * bvh.translation(frame, j);
      pose.rotations[j] = pose.rotations[parent] * bvh.rotation(frame, j);
    }
  }
  return pose;
}

}  // namespace dancelm
