# timing=fixed: a command acts timing.compute_delay seconds after its control instant (a stated compute time,
# reproducible bit for bit); set timing.compute_delay=... (the default here, 0.5 ms, is half the paper's
# 1 ms period: about Fig. 5's IMPC step at N = 15 on a slow machine). impc_bench/sim/timing.py
mode: fixed
compute_delay: 0.0005
