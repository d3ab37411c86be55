# TDC's search space on any robot (kP = omega_n^2, kD = 2 zeta omega_n; gbar one per joint). The gbar
# range is the same for every controller: from below the stability bound (gbar^-1 > 2 M) to far above
# the paper's values. Syntax: impc_bench/study/search_space.py.
space:
  omega_n: tag(log, interval(2.0, 60.0))
  zeta: interval(0.4, 2.0)
  gbar.*: tag(log, interval(3.0, 300.0))
