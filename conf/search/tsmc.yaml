# TSMC's search space: TDC's, plus the sliding layer eps (per joint), alpha, phi and the adaptive law
# (controllers/tsmc.py).
space:
  omega_n: tag(log, interval(2.0, 60.0))
  zeta: interval(0.4, 2.0)
  gbar.*: tag(log, interval(3.0, 300.0))
  epsilon.*: tag(log, interval(1.0e-4, 3.0))
  alpha: tag(log, interval(0.01, 1.0e4))
  phi: tag(log, interval(1.0, 1.0e6))
  law: choice(constant_decay, inverse_decay)
