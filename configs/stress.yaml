# The recorder alone, for benchmarks/bench_recorder.py (the benchmark publishes the samples).
session:
  participant: STRESS
  duration_s: 36
  trials:
    - {name: stress, seed: 0}
roles:
  recorder:
