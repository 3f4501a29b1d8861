#include "audio/wav_reader.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "base/error.h"

namespace dancelm {

namespace {

constexpr uint16_t kFormatPcm = 1;
constexpr uint16_t kFormatFloat = 3;
constexpr uint16_t kFormatExtensible = 0xFFFE;
constexpr int kMaxChannels = 64;
constexpr uint32_t kMaxRate = 1000000;
// The GUID of a WAVE_FORMAT_EXTENSIBLE sub-format after its first two bytes (the format tag):
// KSDATAFORMAT_SUBTYPE_PCM and _IEEE_FLOAT share it.
constexpr unsigned char kGuidTail[14] = {0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80,
                                         0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71};

uint16_t u16(const std::string& b, size_t at) {
  return static_cast<uint16_t>(static_cast<unsigned char>(b[at]) |
                               static_cast<unsigned char>(b[at + 1]) << 8);
}

uint32_t u32(const std::string& b, size_t at) {
  return static_cast<uint32_t>(u16(b, at)) | static_cast<uint32_t>(u16(b, at + 2)) << 16;
}

std::string printable(const std::string& id) {
  std::string out;
  for (char c : id) out += (c >= 32 && c < 127) ? c : '?';
  return out;
}

struct Format {
  uint16_t tag = 0;  // kFormatPcm or kFormatFloat (an extensible file's sub-format)
  bool extensible = false;
  int channels = 0;
  uint32_t rate = 0;
  int bits = 0;
  int block_align = 0;
};

Format parse_format(const std::string& b, size_t at, uint32_t size, const std::string& source) {
  auto fail = [&](const std::string& what) { throw Error(source + ": format chunk: " + what); };
  if (size < 16) fail("holds " + std::to_string(size) + " bytes, at least 16 expected");
  Format f;
  f.tag = u16(b, at);
  f.channels = u16(b, at + 2);
  f.rate = u32(b, at + 4);
  f.block_align = u16(b, at + 12);
  f.bits = u16(b, at + 14);
  if (f.tag == kFormatExtensible) {
    if (size < 40)
      fail("WAVE_FORMAT_EXTENSIBLE with " + std::to_string(size) + " bytes, 40 expected");
    if (u16(b, at + 16) < 22)
      fail("WAVE_FORMAT_EXTENSIBLE extension of " + std::to_string(u16(b, at + 16)) +
           " bytes, 22 expected");
    const int valid_bits = u16(b, at + 18);
    if (valid_bits > f.bits)
      fail(std::to_string(valid_bits) + " valid bits in a " + std::to_string(f.bits) +
           "-bit container");
    if (std::memcmp(b.data() + at + 26, kGuidTail, sizeof kGuidTail) != 0)
      fail("WAVE_FORMAT_EXTENSIBLE sub-format is not a standard (PCM or float) GUID");
    f.extensible = true;
    f.tag = u16(b, at + 24);
  }
  if (f.tag != kFormatPcm && f.tag != kFormatFloat)
    fail("encoding " + std::to_string(f.tag) +
         " is not supported (PCM (1) or IEEE float (3), plain or WAVE_FORMAT_EXTENSIBLE)");
  if (f.channels < 1 || f.channels > kMaxChannels)
    fail(std::to_string(f.channels) + " channels, 1 to " + std::to_string(kMaxChannels) +
         " expected");
  if (f.rate < 1 || f.rate > kMaxRate)
    fail("sample rate " + std::to_string(f.rate) + " Hz, 1 to " + std::to_string(kMaxRate) +
         " expected");
  const bool pcm_bits = f.bits == 8 || f.bits == 16 || f.bits == 24 || f.bits == 32;
  const bool float_bits = f.bits == 32 || f.bits == 64;
  if (f.tag == kFormatPcm && !pcm_bits)
    fail(std::to_string(f.bits) + "-bit PCM is not supported (8, 16, 24 or 32 bit)");
  if (f.tag == kFormatFloat && !float_bits)
    fail(std::to_string(f.bits) + "-bit float is not supported (32 or 64 bit)");
  const int expected_align = f.channels * (f.bits / 8);
  if (f.block_align != expected_align)
    fail("block align " + std::to_string(f.block_align) + " bytes, but " +
         std::to_string(f.channels) + " channels of " + std::to_string(f.bits) + " bits take " +
         std::to_string(expected_align));
  return f;
}

// One sample at `p` as a float: PCM scaled to [-1, 1), float as stored.
float decode_sample(const unsigned char* p, const Format& f) {
  if (f.tag == kFormatFloat) {
    if (f.bits == 32) {
      uint32_t bits = p[0] | p[1] << 8 | p[2] << 16 | static_cast<uint32_t>(p[3]) << 24;
      float v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    uint64_t bits = 0;
    for (int k = 7; k >= 0; --k) bits = bits << 8 | p[k];
    double v;
    std::memcpy(&v, &bits, sizeof v);
    // Beyond float's range the conversion is undefined: such a sample counts as not finite.
    if (!(std::fabs(v) <= std::numeric_limits<float>::max()))
      return std::numeric_limits<float>::quiet_NaN();
    return static_cast<float>(v);
  }
  switch (f.bits) {
    case 8:  // unsigned, 128 is silence
      return (static_cast<int>(p[0]) - 128) / 128.0f;
    case 16:
      return static_cast<int16_t>(p[0] | p[1] << 8) / 32768.0f;
    case 24: {
      int32_t v = p[0] | p[1] << 8 | p[2] << 16;
      if (v & 0x800000) v -= 0x1000000;
      return v / 8388608.0f;
    }
    default: {
      const uint32_t u = p[0] | p[1] << 8 | p[2] << 16 | static_cast<uint32_t>(p[3]) << 24;
      return static_cast<float>(static_cast<int32_t>(u) / 2147483648.0);
    }
  }
}

}  // namespace

Audio parse_wav(const std::string& b, const std::string& source) {
  if (b.size() < 12)
    throw Error(source + ": " + std::to_string(b.size()) +
                " bytes, too short for a WAV file (a 12-byte RIFF header)");
  const std::string riff = b.substr(0, 4);
  if (riff == "RF64") throw Error(source + ": RF64 (64-bit WAV) is not supported");
  if (riff != "RIFF" || b.compare(8, 4, "WAVE") != 0)
    throw Error(source + ": not a WAV file (expected 'RIFF' and 'WAVE' at the start)");

  Format format;
  bool have_format = false;
  size_t data_at = 0;
  uint32_t data_size = 0;
  bool have_data = false;
  size_t at = 12;
  while (b.size() - at >= 8) {
    const std::string id = b.substr(at, 4);
    const uint32_t size = u32(b, at + 4);
    const size_t body = at + 8;
    if (size > b.size() - body)
      throw Error(source + ": chunk '" + printable(id) + "' at byte " + std::to_string(at) +
                  " says " + std::to_string(size) + " bytes, but only " +
                  std::to_string(b.size() - body) + " remain in the file (truncated or damaged)");
    if (id == "fmt ") {
      if (have_format)
        throw Error(source + ": a second format chunk at byte " + std::to_string(at));
      format = parse_format(b, body, size, source);
      have_format = true;
    } else if (id == "data") {
      if (!have_format)
        throw Error(source + ": data chunk at byte " + std::to_string(at) +
                    " comes before the format chunk");
      if (have_data) throw Error(source + ": a second data chunk at byte " + std::to_string(at));
      data_at = body;
      data_size = size;
      have_data = true;
    }
    // Chunks are padded to an even size; a missing pad byte at the very end is tolerated.
    at = body + size + (size & 1);
    if (at > b.size()) at = b.size();
  }
  if (!have_format) throw Error(source + ": no format ('fmt ') chunk");
  if (!have_data) throw Error(source + ": no data chunk");
  if (data_size % format.block_align != 0)
    throw Error(source + ": data chunk of " + std::to_string(data_size) +
                " bytes is not a whole number of " + std::to_string(format.block_align) +
                "-byte sample frames");

  Audio audio;
  audio.source = source;
  audio.rate = format.rate;
  audio.channels = format.channels;
  audio.bits = format.bits;
  audio.encoding = format.tag == kFormatFloat ? "float" : "pcm";
  audio.extensible = format.extensible;
  const size_t frames = data_size / format.block_align;  // within the file's bytes: checked
  audio.samples.resize(frames);
  const int width = format.bits / 8;
  const auto* p = reinterpret_cast<const unsigned char*>(b.data()) + data_at;
  for (size_t t = 0; t < frames; ++t) {
    float sum = 0.0f;
    for (int c = 0; c < format.channels; ++c, p += width) {
      const float v = decode_sample(p, format);
      if (!std::isfinite(v))
        throw Error(source + ": sample " + std::to_string(t) + " of channel " + std::to_string(c) +
                    " is not a finite number");
      sum += v;
    }
    audio.samples[t] = sum / format.channels;
  }
  return audio;
}

Audio read_wav(const std::string& path) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw Error(path + ": cannot open the file");
  const std::streamoff size = file.tellg();
  if (size < 0) throw Error(path + ": cannot read the file's size");
  if (static_cast<uint64_t>(size) > kMaxWavBytes)
    throw Error(path + ": " + std::to_string(size) + " bytes, more than the " +
                std::to_string(kMaxWavBytes) + " a WAV file may have here");
  std::string bytes(static_cast<size_t>(size), '\0');
  file.seekg(0);
  if (!file.read(bytes.data(), size)) throw Error(path + ": cannot read the file");
  return parse_wav(bytes, path);
}

}  // namespace dancelm
