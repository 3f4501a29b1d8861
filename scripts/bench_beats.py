"""Speed of the native beat tracker on a 3-minute track: reading the WAV (44.1 kHz stereo,
16 bit) and tracking its beats (dancelm_native.read_wav, track_beats), one thread (the
tracker uses no threads), R runs, the median. Prints one JSON line with wall-clock and
process CPU seconds (on a shared machine the wall clock also counts other programs' turns),
the tempo found and the true one; and the add-on's path without Blender's decoder (the
strip's samples mixed at 22.05 kHz as the scene plays them, addon/dancelm/core/music.py,
then tracked). The target: at most 2 s for the whole analysis.

    bench_beats.py [--seconds 180] [--repeats 5] [--rate 44100]

A figure-printing script, not a timed test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np

import dancelm_native as dn
from dancelm.core import music  # the add-on's bpy-free part
from dancelm_tools import synth_audio


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=180.0)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--rate", type=int, default=44100)
    args = p.parse_args(argv)
    drums = synth_audio.drums(121.7, 0.42, seconds=args.seconds, rate=args.rate, noise=0.02)
    tonal = synth_audio.tonal(121.7, 0.42, seconds=args.seconds, rate=args.rate)
    mix = 0.6 * drums.samples + 0.4 * tonal.samples
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "track.wav")
        synth_audio.write_wav(path, mix, args.rate, encoding="pcm16", channels=2)
        rows = []
        for _ in range(args.repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            audio = dn.read_wav(path)
            w1, c1 = time.perf_counter(), time.process_time()
            found = dn.track_beats(audio["samples"], audio["rate"])
            w2, c2 = time.perf_counter(), time.process_time()
            strip = music.Strip("song", 1, 1, 1 + int(args.seconds * 24))
            stereo = np.stack([audio["samples"], audio["samples"]], axis=1)
            music.beats_of_mix(music.mix_strips([(strip, stereo, audio["rate"])], 24.0))
            w3, c3 = time.perf_counter(), time.process_time()
            rows.append((w1 - w0, c1 - c0, w2 - w1, c2 - c1, w2 - w0, c2 - c0, w3 - w2, c3 - c2))
    med = [statistics.median(r[k] for r in rows) for k in range(8)]
    beats = np.asarray(found["beats"])
    out = {
        "seconds_of_audio": args.seconds,
        "rate": args.rate,
        "repeats": args.repeats,
        "read_wall_s": round(med[0], 3),
        "read_cpu_s": round(med[1], 3),
        "track_wall_s": round(med[2], 3),
        "track_cpu_s": round(med[3], 3),
        "total_wall_s": round(med[4], 3),
        "total_cpu_s": round(med[5], 3),
        "addon_mix_and_track_wall_s": round(med[6], 3),
        "addon_mix_and_track_cpu_s": round(med[7], 3),
        "bpm": round(found["bpm"], 3),
        "true_bpm": round(drums.bpm, 3),
        "beats": int(beats.size),
        "load_average": os.getloadavg()[0],
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
