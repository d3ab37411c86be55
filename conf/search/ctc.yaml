# CTC's search space on any robot: the error dynamics only (kP = omega_n^2, kD = 2 zeta omega_n), the
# same ranges as TDC's (conf/search/tdc.yaml); no gbar (the inertia is the model's M(q)). ctc.model stays
# as configured (nominal by default). Syntax: impc_bench/study/search_space.py.
space:
  omega_n: tag(log, interval(2.0, 60.0))
  zeta: interval(0.4, 2.0)
