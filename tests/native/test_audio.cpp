// The audio layer: the WAV reader's refusals (each names the file and the problem), the
// FFT against a direct transform, the beat grid, tempo folding and beat-time files. The
// tracker's accuracy on synthesised music is tested in tests/python/native/test_beats.py.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdint>
#include <string>
#include <vector>

#include "audio/beat_file.h"
#include "audio/beat_grid.h"
#include "audio/beat_tracker.h"
#include "audio/fft.h"
#include "audio/wav_reader.h"
#include "error_of.h"

namespace dancelm {
namespace {

void put16(std::string& b, uint16_t v) {
  b += static_cast<char>(v & 0xFF);
  b += static_cast<char>(v >> 8);
}
void put32(std::string& b, uint32_t v) {
  put16(b, v & 0xFFFF);
  put16(b, v >> 16);
}

// A WAV file: format `tag`, `bits`, `channels`, `rate`, and `data` as the data chunk.
std::string wav(uint16_t tag, int bits, int channels, uint32_t rate, const std::string& data,
                int block_align = -1) {
  std::string fmt;
  put16(fmt, tag);
  put16(fmt, static_cast<uint16_t>(channels));
  put32(fmt, rate);
  const int align = block_align >= 0 ? block_align : channels * bits / 8;
  put32(fmt, rate * align);
  put16(fmt, static_cast<uint16_t>(align));
  put16(fmt, static_cast<uint16_t>(bits));
  std::string body = "WAVEfmt ";
  put32(body, static_cast<uint32_t>(fmt.size()));
  body += fmt + "data";
  put32(body, static_cast<uint32_t>(data.size()));
  body += data;
  std::string file = "RIFF";
  put32(file, static_cast<uint32_t>(body.size()));
  return file + body;
}

std::string pcm16(const std::vector<int16_t>& values) {
  std::string d;
  for (int16_t v : values) put16(d, static_cast<uint16_t>(v));
  return d;
}

TEST(Wav, ReadsPcm16StereoAsTheChannelsMean) {
  const Audio a = parse_wav(wav(1, 16, 2, 8000, pcm16({16384, 0, -32768, -32768})), "t.wav");
  EXPECT_EQ(a.rate, 8000);
  EXPECT_EQ(a.channels, 2);
  EXPECT_EQ(a.encoding, "pcm");
  ASSERT_EQ(a.samples.size(), 2u);
  EXPECT_FLOAT_EQ(a.samples[0], 0.25f);
  EXPECT_FLOAT_EQ(a.samples[1], -1.0f);
}

TEST(Wav, ReadsPcm24WithItsSign) {
  const std::string data = {'\xFF', '\xFF', '\x7F', '\x00', '\x00', '\x80'};  // max, min
  const Audio a = parse_wav(wav(1, 24, 1, 44100, data), "t.wav");
  ASSERT_EQ(a.samples.size(), 2u);
  EXPECT_NEAR(a.samples[0], 1.0f, 1e-6);
  EXPECT_FLOAT_EQ(a.samples[1], -1.0f);
}

TEST(Wav, RefusesDamagedAndLyingFilesNamingThem) {
  const std::string good = wav(1, 16, 1, 8000, pcm16({1, 2, 3, 4}));
  EXPECT_NE(error_of([&] { parse_wav(good.substr(0, 8), "short.wav"); }).find("short.wav: 8 bytes"),
            std::string::npos);
  std::string not_wave = good;
  not_wave.replace(8, 4, "AVI ");
  EXPECT_NE(error_of([&] { parse_wav(not_wave, "x.wav"); }).find("x.wav: not a WAV file"),
            std::string::npos);
  // The data chunk claims more bytes than the file holds (a truncated download).
  const std::string truncated = good.substr(0, good.size() - 3);
  EXPECT_NE(error_of([&] {
              parse_wav(truncated, "cut.wav");
            }).find("cut.wav: chunk 'data' at byte 36 says 8 bytes, but only 5 remain"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(1, 12, 1, 8000, ""), "b.wav");
            }).find("b.wav: format chunk: 12-bit PCM is not supported"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(1, 16, 2, 8000, "", 2), "a.wav");
            }).find("a.wav: format chunk: block align 2 bytes, but 2 channels of 16 bits take 4"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(2, 16, 1, 8000, ""), "adpcm.wav");
            }).find("adpcm.wav: format chunk: encoding 2 is not supported"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(1, 16, 1, 0, ""), "r.wav");
            }).find("r.wav: format chunk: sample rate 0 Hz"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(1, 16, 2, 8000, pcm16({1, 2, 3})), "p.wav");
            }).find("p.wav: data chunk of 6 bytes is not a whole number of 4-byte sample frames"),
            std::string::npos);
  std::string nan_float;
  put32(nan_float, 0x7FC00000u);
  EXPECT_NE(error_of([&] {
              parse_wav(wav(3, 32, 1, 8000, nan_float), "n.wav");
            }).find("n.wav: sample 0 of channel 0 is not a finite number"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              read_wav("/nonexistent/song.wav");
            }).find("/nonexistent/song.wav: cannot open"),
            std::string::npos);
}

TEST(Fft, MatchesTheDirectTransform) {
  const int n = 64;
  std::vector<std::complex<float>> x(n);
  for (int i = 0; i < n; ++i) x[i] = {std::sin(0.3f * i * i), std::cos(1.7f * i)};
  std::vector<std::complex<float>> y = x;
  Fft(n).forward(y.data());
  for (int k = 0; k < n; ++k) {
    std::complex<double> s = 0;
    for (int i = 0; i < n; ++i)
      s += std::complex<double>(x[i]) * std::polar(1.0, -2 * M_PI * k * i / n);
    EXPECT_NEAR(std::abs(std::complex<double>(y[k]) - s), 0.0, 1e-4) << "bin " << k;
  }
  EXPECT_NE(error_of([] { Fft(48); }).find("not a power of two"), std::string::npos);
}

TEST(BeatGrid, PhaseFollowsEachGapAndExtendsTheNearestOne) {
  // Beats at 1.0, 1.5, 2.5 s (120 then 60 BPM), 10 fps from t = 0.
  const auto g = beat_grid({1.0, 1.5, 2.5}, 10.0, 40, 0.0);
  EXPECT_TRUE(g[0].has_beat);           // before the first beat: 0.5 s gap extended
  EXPECT_NEAR(g[0].phase, 0.0, 1e-9);   // t = 0 is a beat of the extended grid
  EXPECT_NEAR(g[2].phase, 0.4, 1e-9);   // t = 0.2
  EXPECT_NEAR(g[12].phase, 0.4, 1e-9);  // t = 1.2 in [1.0, 1.5)
  EXPECT_NEAR(g[12].bpm, 120.0, 1e-9);
  EXPECT_NEAR(g[20].phase, 0.5, 1e-9);  // t = 2.0 in [1.5, 2.5)
  EXPECT_NEAR(g[20].bpm, 60.0, 1e-9);
  EXPECT_NEAR(g[30].phase, 0.5, 1e-9);  // t = 3.0: the last gap (1 s) extended
  for (const auto& f : g) EXPECT_TRUE(f.phase >= 0.0 && f.phase < 1.0);
  EXPECT_FALSE(beat_grid({1.0}, 10.0, 5)[0].has_beat);  // one beat: no tempo
  EXPECT_NE(
      error_of([] { beat_grid({1.0, 1.0}, 10.0, 5); }).find("beat 2 at 1 s does not come after"),
      std::string::npos);
}

TEST(BeatGrid, SteadyBeatsCoverTheRange) {
  const auto b = steady_beats(120.0, 0.25, 0.0, 2.0);
  ASSERT_GE(b.size(), 5u);
  EXPECT_LE(b.front(), 0.0);
  EXPECT_GE(b.back(), 2.0);
  for (size_t k = 1; k < b.size(); ++k) EXPECT_NEAR(b[k] - b[k - 1], 0.5, 1e-12);
  EXPECT_NEAR(std::remainder(0.25 - b.front(), 0.5), 0.0, 1e-12);
}

TEST(TempoFold, HalvesDoublesAndSaysSo) {
  EXPECT_EQ(fold_tempo(118).factor, 1.0);
  EXPECT_EQ(fold_tempo(118).message, "");
  const TempoFold fast = fold_tempo(172);
  EXPECT_EQ(fast.factor, 0.5);
  EXPECT_DOUBLE_EQ(fast.bpm, 86);
  EXPECT_EQ(fast.message, "172 BPM is outside the 80-135 BPM the model learned: halved to 86 BPM");
  EXPECT_EQ(fold_tempo(60).factor, 2.0);
  EXPECT_EQ(fold_tempo(30).factor, 4.0);
  // 140: halving gives 70 (further from the range, in octaves, than 140 is): kept, said.
  const TempoFold between = fold_tempo(140);
  EXPECT_EQ(between.factor, 1.0);
  EXPECT_NE(between.message.find("does not bring it inside"), std::string::npos);
  EXPECT_EQ(fold_beats({0, 1, 2, 3, 4}, 0.5), (std::vector<double>{0, 2, 4}));
  EXPECT_EQ(fold_beats({0, 1, 2}, 2.0), (std::vector<double>{0, 0.5, 1, 1.5, 2}));
  const ModelBeats mb = beats_for_model({0, 0.35, 0.7, 1.05, 1.4});  // 171.4 BPM
  EXPECT_NEAR(mb.detected_bpm, 60 / 0.35, 1e-9);
  EXPECT_NEAR(mb.fold.bpm, 30 / 0.35, 1e-9);
  EXPECT_EQ(mb.beats, (std::vector<double>{0, 0.7, 1.4}));
}

TEST(BeatFile, ReadsFirstFieldsAndRefusesBadLines) {
  const auto b = parse_beat_times("# beats\n0.5\n\n1.0\t1.0\tlabel\n1.5, x\n", "b.txt");
  EXPECT_EQ(b, (std::vector<double>{0.5, 1.0, 1.5}));
  EXPECT_EQ(error_of([] { parse_beat_times("0.5\nabc\n", "b.txt"); }),
            "b.txt: line 2: 'abc' is not a time in seconds");
  EXPECT_NE(error_of([] {
              parse_beat_times("1\n0.5\n", "b.txt");
            }).find("b.txt: line 2: beat at 0.5 s does not come after"),
            std::string::npos);
  EXPECT_EQ(error_of([] { parse_beat_times("nan\n", "b.txt"); }),
            "b.txt: line 1: 'nan' is not a time in seconds");
}

TEST(BeatTracker, SilenceHasNoBeat) {
  const BeatTrack t = track_beats(std::vector<float>(8000 * 5, 0.0f), 8000);
  EXPECT_EQ(t.bpm, 0.0);
  EXPECT_TRUE(t.beats.empty());
  EXPECT_NE(error_of([] { track_beats(std::vector<float>(100), 500); }).find("too low"),
            std::string::npos);
}

TEST(BeatTracker, FindsAClickTrack) {
  // Clicks (5 ms bursts of a 2 kHz tone) at 100 BPM from 0.3 s, 20 s at 16 kHz.
  const double rate = 16000, gap = 0.6;
  std::vector<float> s(static_cast<size_t>(20 * rate), 0.0f);
  for (double t = 0.3; t < 19.9; t += gap)
    for (int i = 0; i < 80; ++i)
      s[static_cast<size_t>(t * rate) + i] = 0.5f * std::sin(2 * M_PI * 2000 * i / rate);
  const BeatTrack t = track_beats(s, rate);
  EXPECT_NEAR(t.bpm, 100.0, 1.0);
  ASSERT_GE(t.beats.size(), 30u);
  for (size_t k = 0; k < t.beats.size(); ++k)
    EXPECT_NEAR(std::remainder(t.beats[k] - 0.3, gap), 0.0, 0.03) << "beat " << k;
}

}  // namespace
}  // namespace dancelm
