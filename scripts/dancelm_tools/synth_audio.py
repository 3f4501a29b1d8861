"""Synthesised music at known beats, for the beat tracker's tests and benchmark (nothing can
be downloaded here): drum patterns (kick, snare, hi-hat on eighths, optionally swung) and
tonal material (a bass note and a chord on each beat, no drums), at any tempo, with a first
beat at any offset, a tempo that may drift, and noise; and WAV files of them in every
encoding the native reader supports (PCM 8/16/24/32 bit, float 32/64 bit, plain or
WAVE_FORMAT_EXTENSIBLE, mono or stereo).

numpy only (it runs in Blender's Python too). Every track returns its samples and the true
beat times, so a test can hold the tracker to them.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from dancelm_tools.output_paths import write_via_temporary


@dataclass
class Track:
    samples: np.ndarray  # float32 mono in [-1, 1]
    rate: int
    beats: np.ndarray  # true beat times, seconds
    bpm: float  # the mean tempo (60 / mean beat gap)
    name: str


def beat_times(bpm: float, first_beat: float, seconds: float, end_bpm: float | None = None):
    """Beats from `first_beat` to `seconds`, the tempo moving linearly in time from `bpm` to
    `end_bpm` (default: steady), found by integrating the tempo."""
    end_bpm = bpm if end_bpm is None else end_bpm
    beats, t = [], first_beat
    while t < seconds:
        beats.append(t)
        tempo = bpm + (end_bpm - bpm) * t / seconds
        t += 60.0 / tempo
    return np.array(beats)


def _place(out: np.ndarray, sound: np.ndarray, at: float, rate: int, gain: float) -> None:
    i = int(round(at * rate))
    if i >= len(out):
        return
    n = min(len(sound), len(out) - i)
    out[i : i + n] += gain * sound[:n]


def _kick(rate: int) -> np.ndarray:
    t = np.arange(int(0.18 * rate)) / rate
    freq = 50 + 100 * np.exp(-t / 0.03)  # a falling sweep
    return np.sin(2 * np.pi * np.cumsum(freq) / rate) * np.exp(-t / 0.06)


def _noise_burst(rate: int, seconds: float, decay: float, rng, highpass: bool) -> np.ndarray:
    n = int(seconds * rate)
    noise = rng.standard_normal(n)
    if highpass:
        noise = np.diff(noise, prepend=0.0)  # tilts the burst toward the treble
    return noise / np.max(np.abs(noise)) * np.exp(-np.arange(n) / (decay * rate))


def _tone(rate: int, freq: float, seconds: float, harmonics: int = 4) -> np.ndarray:
    t = np.arange(int(seconds * rate)) / rate
    wave = sum(np.sin(2 * np.pi * freq * h * t) / h for h in range(1, harmonics + 1))
    attack = np.minimum(1.0, t / 0.005)
    return wave * attack * np.exp(-t / (0.4 * seconds))


def drums(
    bpm: float,
    first_beat: float = 0.5,
    seconds: float = 20.0,
    rate: int = 22050,
    swing: float = 0.5,
    noise: float = 0.0,
    end_bpm: float | None = None,
    seed: int = 0,
) -> Track:
    """Kick on beats 1 and 3, snare on 2 and 4, hi-hats on every beat and off-beat; `swing`:
    where the off-beat hat falls within the beat (0.5 straight, 2/3 a triplet swing);
    `noise`: the standard deviation of white noise added (the drums peak near 0.5)."""
    rng = np.random.default_rng(seed)
    beats = beat_times(bpm, first_beat, seconds, end_bpm)
    out = np.zeros(int(seconds * rate))
    kick, snare = _kick(rate), _noise_burst(rate, 0.12, 0.03, rng, highpass=False)
    hat = _noise_burst(rate, 0.04, 0.008, rng, highpass=True)
    for k, t in enumerate(beats):
        _place(out, kick if k % 2 == 0 else snare, t, rate, 0.5 if k % 2 == 0 else 0.35)
        _place(out, hat, t, rate, 0.15)
        gap = beats[k + 1] - t if k + 1 < len(beats) else 60.0 / bpm
        _place(out, hat, t + swing * gap, rate, 0.1)
    out += noise * rng.standard_normal(len(out))
    return _track(out, rate, beats, "drums")


def tonal(
    bpm: float,
    first_beat: float = 0.5,
    seconds: float = 20.0,
    rate: int = 22050,
    noise: float = 0.0,
    end_bpm: float | None = None,
    seed: int = 0,
) -> Track:
    """No drums: a bass note on every beat and a three-note chord that changes every two
    beats (a I-vi-IV-V progression), plucked, decaying."""
    rng = np.random.default_rng(seed)
    beats = beat_times(bpm, first_beat, seconds, end_bpm)
    out = np.zeros(int(seconds * rate))
    roots = [110.0, 92.5, 73.4, 82.4]  # A2, F#2, D2, E2
    for k, t in enumerate(beats):
        root = roots[(k // 4) % len(roots)]
        _place(out, _tone(rate, root, 0.5), t, rate, 0.3)
        if k % 2 == 0:
            chord = sum(_tone(rate, 2 * root * r, 0.8, 3) for r in (1.0, 1.26, 1.5))
            _place(out, chord, t, rate, 0.08)
    out += noise * rng.standard_normal(len(out))
    return _track(out, rate, beats, "tonal")


def _track(out: np.ndarray, rate: int, beats: np.ndarray, name: str) -> Track:
    peak = np.max(np.abs(out))
    if peak > 0.99:
        out = out * (0.99 / peak)
    gaps = np.diff(beats)
    return Track(out.astype(np.float32), rate, beats, 60.0 / float(np.mean(gaps)), name)


# --- WAV files ------------------------------------------------------------------------------

# (format tag, bits) of each encoding; "ext" variants write WAVE_FORMAT_EXTENSIBLE.
ENCODINGS = {
    "pcm8": (1, 8),
    "pcm16": (1, 16),
    "pcm24": (1, 24),
    "pcm32": (1, 32),
    "float32": (3, 32),
    "float64": (3, 64),
}
_GUID_TAIL = bytes([0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xAA, 0, 0x38, 0x9B, 0x71])


def encode_samples(frames: np.ndarray, tag: int, bits: int) -> bytes:
    """Interleaved little-endian sample bytes of (n, channels) floats in [-1, 1]."""
    x = np.clip(np.asarray(frames, dtype=np.float64), -1.0, 1.0).reshape(-1)
    if tag == 3:
        return x.astype("<f4" if bits == 32 else "<f8").tobytes()
    if bits == 8:
        return np.round(x * 127 + 128).astype(np.uint8).tobytes()
    scale = float(2 ** (bits - 1) - 1)
    ints = np.round(x * scale).astype(np.int64)
    if bits == 16:
        return ints.astype("<i2").tobytes()
    if bits == 32:
        return ints.astype("<i4").tobytes()
    raw = ints.astype("<i4").view(np.uint8).reshape(-1, 4)[:, :3]  # 24 bit: the low 3 bytes
    return raw.tobytes()


def wav_bytes(
    samples: np.ndarray,
    rate: int,
    encoding: str = "pcm16",
    channels: int = 1,
    extensible: bool = False,
    extra_chunks: bytes = b"",
) -> bytes:
    """A WAV file of mono `samples` (copied to `channels`, the second one at 0.8 gain so a
    downmix is an average, not a copy); `extra_chunks` (raw chunk bytes) go before 'fmt '."""
    tag, bits = ENCODINGS[encoding]
    mono = np.asarray(samples, dtype=np.float64)
    frames = np.stack([mono * (1.0 if c == 0 else 0.8) for c in range(channels)], axis=1)
    data = encode_samples(frames, tag, bits)
    align = channels * bits // 8
    fmt = struct.pack(
        "<HHIIHH", 0xFFFE if extensible else tag, channels, rate, rate * align, align, bits
    )
    if extensible:
        mask = (1 << channels) - 1
        fmt += struct.pack("<HHI", 22, bits, mask) + struct.pack("<H", tag) + _GUID_TAIL
    chunks = extra_chunks + _chunk(b"fmt ", fmt) + _chunk(b"data", data)
    return b"RIFF" + struct.pack("<I", 4 + len(chunks)) + b"WAVE" + chunks


def _chunk(name: bytes, body: bytes) -> bytes:
    return name + struct.pack("<I", len(body)) + body + (b"\0" if len(body) % 2 else b"")


def write_wav(path: str, samples: np.ndarray, rate: int, **options) -> None:
    """wav_bytes written to `path` (through a temporary name, renamed)."""
    with write_via_temporary(path) as tmp, open(tmp, "wb") as f:
        f.write(wav_bytes(samples, rate, **options))
