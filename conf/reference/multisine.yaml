# reference=multisine: per joint a band-limited sum of sines drawn from reference.seed, over the cosine's
# range and no faster than its peak speed, started from rest (impc_bench/sim/reference.py, docs/model.md).
family: multisine
multisine:
  base_period: 10.0       # s: every frequency a whole multiple of 1/10 Hz (periodic after the ramp)
  max_frequency_hz: 0.5   # band limit
  harmonics: 3            # sines per joint
  ramp: 2.5               # s, quintic start from rest
