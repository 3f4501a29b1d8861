// Tokenizer: Clip <-> channel values <-> bin ids <-> text (docs/FORMAT.md).
#include "tokens/tokenizer.h"

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "tokens/condition_labels.h"
#include "tokens/quantization_report.h"
#include "tokens/range_fitting.h"
#include "tokens/text_alphabet.h"
#include "tokens/text_form.h"

namespace dancelm {

namespace {

// Validated before the channel transform reads its joints.
TokenizerSpec validated(TokenizerSpec spec) {
  spec.validate("tokenizer spec");
  return spec;
}
}  // namespace

Tokenizer::Tokenizer(TokenizerSpec spec) : spec_(validated(std::move(spec))), transform_(spec_) {
  int offset = spec_.bins + 2;
  for (const char* g : kConditionGroups) {
    group_offset_.push_back(offset);
    offset += static_cast<int>(spec_.conditions.at(g).size());
  }
}

int Tokenizer::vocab_size() const {
  return group_offset_.back() +
         static_cast<int>(spec_.conditions.at(kConditionGroups.back()).size());
}

int Tokenizer::condition_id(const std::string& group, const std::string& value) const {
  for (size_t g = 0; g < kConditionGroups.size(); ++g) {
    if (group != kConditionGroups[g]) continue;
    const auto& values = spec_.conditions.at(group);
    // An alias (AIST++'s gKR for krump) or another case stands for its value.
    auto it =
        std::find(values.begin(), values.end(), resolve_condition_value(group, value, values));
    if (it != values.end()) return group_offset_[g] + static_cast<int>(it - values.begin());
    std::string valid;
    for (const auto& v : values) valid += (valid.empty() ? "" : ", ") + v;
    throw Error("unknown " + group + " '" + value + "' (valid: " + valid + ")");
  }
  throw Error("unknown conditioning group '" + group + "' (valid: dancer, genre, music, source)");
}

std::string Tokenizer::token_name(int id) const {
  if (is_bin(id)) return alphabet_char(id);
  if (id == sep_id()) return "<sep>";
  if (id == bos_id()) return "<bos>";
  for (size_t g = kConditionGroups.size(); g-- > 0;) {
    if (id >= group_offset_[g]) {
      const auto& values = spec_.conditions.at(kConditionGroups[g]);
      const int k = id - group_offset_[g];
      if (k < static_cast<int>(values.size()))
        return "<" + std::string(kConditionGroups[g]) + ":" + values[k] + ">";
      break;
    }
  }
  throw Error("token id " + std::to_string(id) + " is out of range (vocabulary of " +
              std::to_string(vocab_size()) + ")");
}

std::vector<int> Tokenizer::prefix(const Conditions& conditions) const {
  for (const auto& [group, value] : conditions)
    condition_id(group, value);  // unknown group -> error
  std::vector<int> ids = {bos_id()};
  for (const char* g : kConditionGroups) {
    auto it = conditions.find(g);
    ids.push_back(condition_id(g, it == conditions.end() ? "none" : it->second));
  }
  return ids;
}

std::vector<int> Tokenizer::joint_channels(const std::string& joint) const {
  const int smpl = smpl_joint_index(joint);
  const std::vector<int>& kept_joints = transform_.kept();
  auto it = std::find(kept_joints.begin(), kept_joints.end(), smpl);
  if (it == kept_joints.end()) {
    std::string kept;
    for (const auto& j : spec_.joints) kept += (kept.empty() ? "" : ", ") + j;
    throw Error("joint '" + joint + "' is not one of the tokenizer's joints (" + kept + ")");
  }
  const int first = spec_.joint_channel_offset() + 3 * static_cast<int>(it - kept_joints.begin());
  return {first, first + 1, first + 2};
}

int Tokenizer::bin_of(int channel, double value) const {
  const ChannelRange& r = spec_.channels.at(channel);
  const double u = (value - r.lo) / (r.hi - r.lo) * spec_.bins;
  return static_cast<int>(std::clamp(std::floor(u), 0.0, static_cast<double>(spec_.bins - 1)));
}

double Tokenizer::bin_centre(int channel, int bin) const {
  const ChannelRange& r = spec_.channels.at(channel);
  return r.lo + (bin + 0.5) * (r.hi - r.lo) / spec_.bins;
}

std::vector<int> Tokenizer::encode_frames(const Clip& clip) const {
  const std::vector<double> values = channel_values(clip);
  const int C = channels();
  std::vector<int> ids(values.size());
  for (size_t k = 0; k < values.size(); ++k) ids[k] = bin_of(static_cast<int>(k % C), values[k]);
  return ids;
}

std::vector<int> Tokenizer::encode(const Clip& clip, const Conditions& conditions) const {
  std::vector<int> ids = prefix(conditions);
  const std::vector<int> frames = encode_frames(clip);
  const int C = channels();
  ids.reserve(ids.size() + frames.size() / C * (C + 1));
  for (size_t k = 0; k < frames.size(); ++k) {
    ids.push_back(frames[k]);
    if (k % C == static_cast<size_t>(C - 1)) ids.push_back(sep_id());
  }
  return ids;
}

Conditions Tokenizer::decode_conditions(const std::vector<int>& ids) const {
  Conditions out;
  if (ids.empty() || ids[0] != bos_id()) return out;
  if (static_cast<int>(ids.size()) < prefix_length())
    throw Error("token sequence ends inside its conditioning prefix");
  for (size_t g = 0; g < kConditionGroups.size(); ++g) {
    const int id = ids[1 + g];
    const auto& values = spec_.conditions.at(kConditionGroups[g]);
    const int k = id - group_offset_[g];
    if (k < 0 || k >= static_cast<int>(values.size()))
      throw Error("token " + std::to_string(1 + g) + ": expected a " + kConditionGroups[g] +
                  " token, got id " + std::to_string(id));
    out[kConditionGroups[g]] = values[k];
  }
  return out;
}

std::vector<int> Tokenizer::frame_bins(const std::vector<int>& ids) const {
  size_t pos = 0;
  if (!ids.empty() && ids[0] == bos_id()) {
    decode_conditions(ids);  // checks the prefix
    pos = prefix_length();
  }
  const int C = channels();
  std::vector<int> bins;
  while (pos < ids.size()) {
    for (int c = 0; c < C; ++c, ++pos) {
      if (pos >= ids.size())
        throw Error("token sequence ends inside a frame (at token " + std::to_string(pos) +
                    ", channel " + spec_.channels[c].name + ")");
      if (!is_bin(ids[pos]))
        throw Error("token " + std::to_string(pos) + ": expected a bin for channel " +
                    spec_.channels[c].name + ", got id " + std::to_string(ids[pos]));
      if (!allowed_bin(c, ids[pos]))
        throw Error("token " + std::to_string(pos) + ": contact channel " + spec_.channels[c].name +
                    " allows only bins 0 and " + std::to_string(spec_.bins - 1) + ", got " +
                    std::to_string(ids[pos]));
      bins.push_back(ids[pos]);
    }
    if (pos < ids.size()) {
      if (ids[pos] != sep_id())
        throw Error("token " + std::to_string(pos) + ": expected the frame separator, got id " +
                    std::to_string(ids[pos]));
      ++pos;
    }
  }
  return bins;
}

Clip Tokenizer::decode(const std::vector<int>& ids, const RootState& start) const {
  const std::vector<int> bins = frame_bins(ids);
  const int C = channels();
  std::vector<double> values(bins.size());
  for (size_t k = 0; k < bins.size(); ++k) values[k] = bin_centre(static_cast<int>(k % C), bins[k]);
  return clip_from_channels(values, start);
}

std::vector<int> Tokenizer::decode_contacts(const std::vector<int>& ids) const {
  if (!spec_.contact_channels)
    throw Error("decode_contacts: this tokenizer has no contact channels");
  const std::vector<int> bins = frame_bins(ids);
  const int C = channels();
  std::vector<int> out;
  out.reserve(bins.size() / C * kContactChannels);
  for (size_t k = 0; k < bins.size(); k += C)
    for (int c = 0; c < kContactChannels; ++c) out.push_back(bins[k + c] == 0 ? 0 : 1);
  return out;
}

RootState Tokenizer::start_state(const Clip& clip, int frame) const {
  RootState state = root_state_at(clip, frame);
  state.floor = floor_height(clip);
  return state;
}

std::string Tokenizer::to_text(const std::vector<int>& ids) const {
  return tokens_to_text(*this, ids);
}

std::vector<int> Tokenizer::from_text(const std::string& text) const {
  return tokens_from_text(*this, text);
}

QuantizationReport Tokenizer::quantization_report(const Clip& clip) const {
  return dancelm::quantization_report(*this, clip);
}

TokenizerSpec Tokenizer::fit(const TokenizerSpec& base, const std::vector<Clip>& clips,
                             double percentile) {
  return fit_channel_ranges(base, clips, percentile);
}

}  // namespace dancelm
