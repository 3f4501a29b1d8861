// libFuzzer harness: the WAV reader, and the beat tracker and beat grid on whatever audio
// it accepts.
//
// Input: the bytes of a WAV file. Seeds: short synthesised tracks in every encoding the
// reader supports (PCM 8/16/24/32 bit, float 32/64 bit, plain and WAVE_FORMAT_EXTENSIBLE,
// mono and stereo, with extra chunks and an odd-sized one), written by
// tests/fuzz/make_seeds.py; dictionary tests/fuzz/fuzz_wav.dict.
#include <cmath>
#include <cstdint>
#include <string>

#include "audio/beat_grid.h"
#include "audio/beat_tracker.h"
#include "audio/wav_reader.h"
#include "fuzz_support.h"

using namespace dancelm;

namespace {

const std::string kSource = "fuzz.wav";

// What the tracker promises for any audio: a tempo >= 0, increasing finite beats, and a
// grid over them whose phases lie in [0, 1).
void check_beats(const Audio& audio) {
  BeatTrack track;
  try {
    track = track_beats(audio.samples, audio.rate);
  } catch (const Error& e) {
    // The only refusal: a rate too low to track.
    if (audio.rate >= 1000) fuzz::finding(std::string("track_beats refused: ") + e.what());
    return;
  }
  if (!(track.bpm >= 0) || !std::isfinite(track.bpm)) fuzz::finding("a tempo that is not >= 0");
  for (size_t k = 0; k < track.beats.size(); ++k) {
    if (!std::isfinite(track.beats[k])) fuzz::finding("a beat time that is not finite");
    if (k > 0 && !(track.beats[k] > track.beats[k - 1])) fuzz::finding("beats not increasing");
  }
  if (track.beats.size() < 2) return;
  for (const BeatFrame& f : beat_grid(track.beats, 30.0, 60, track.beats.front() - 0.5))
    if (!f.has_beat || !(f.phase >= 0.0 && f.phase < 1.0) || !(f.bpm > 0))
      fuzz::finding("a grid frame without a beat, or a phase outside [0, 1)");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  Audio audio;
  try {
    audio = parse_wav(bytes, kSource);
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, kSource);
    return 0;
  }
  if (audio.samples.size() > size) fuzz::finding("more samples than bytes");
  for (float s : audio.samples)
    if (!std::isfinite(s)) fuzz::finding("a sample that is not finite");
  if (audio.encoding == "pcm")
    for (float s : audio.samples)
      if (s < -1.0f || s > 1.0f) fuzz::finding("a PCM sample outside [-1, 1]");
  check_beats(audio);
  return 0;
}
