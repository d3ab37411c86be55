# IMPC's search space: gbar per joint (the same range as the baselines'), the position and velocity
# blocks of Q, and R per joint (Q's previous-state blocks stay at the paper's 50, 1). N stays 15.
space:
  gbar.*: tag(log, interval(3.0, 300.0))
  q_weights.0: tag(log, interval(50.0, 5.0e5))
  q_weights.1: tag(log, interval(0.1, 1000.0))
  r_weights.*: tag(log, interval(0.01, 500.0))
