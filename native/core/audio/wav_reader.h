// WAV files (RIFF WAVE): PCM 8, 16, 24 and 32 bit, IEEE float 32 and 64 bit, plain or
// WAVE_FORMAT_EXTENSIBLE, any channel count (downmixed to mono) and any rate. The beat
// tracker (beat_tracker.h) reads what this returns.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace dancelm {

struct Audio {
  std::string source;          // file path (or a label), used in error messages
  double rate = 0.0;           // samples per second
  int channels = 0;            // channels in the file (samples below are their mean)
  int bits = 0;                // bits per sample in the file
  std::string encoding;        // "pcm" or "float"
  bool extensible = false;     // the format chunk was WAVE_FORMAT_EXTENSIBLE
  std::vector<float> samples;  // mono, in [-1, 1] for PCM

  double seconds() const { return rate > 0 ? static_cast<double>(samples.size()) / rate : 0.0; }
};

// The longest file read_wav accepts: 2 GiB (about 3 hours of 48 kHz stereo 24-bit audio).
constexpr uint64_t kMaxWavBytes = uint64_t(1) << 31;

// Parses the bytes of a WAV file. `source` names it in error messages. Throws
// dancelm::Error naming the source and what is wrong: not RIFF/WAVE, a chunk whose size
// runs past the end of the file, no or a second format chunk, no data chunk, an unsupported
// encoding or bit depth, sizes that disagree (block align, a partial sample frame),
// rates and channel counts out of range, non-finite float samples.
Audio parse_wav(const std::string& bytes, const std::string& source);
// Reads and parses a file; an unreadable or too large file is a dancelm::Error naming it.
Audio read_wav(const std::string& path);

}  // namespace dancelm
