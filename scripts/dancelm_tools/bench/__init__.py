"""The benchmarks behind scripts/bench_sampler.py, bench_frame_sampler.py and bench_train.py
(figure-printing scripts, not timed tests); process.py has what they share."""
