# @package _global_
# Tuned presets: one per controller, found by scripts/tune.py (README, 'Tuning'); select with tuning=tuned.
# Found on 2026-12-14 at commit 356d910e50; Optuna 2.10.1 multi-objective TPE (conf/search/common.yaml), seed 0.
# Trials per controller: {'impc': 250, 'tdc': 250, 'tsmc': 250}; episode: Scenario 1, 10 s.
# Objectives (both minimised): mean RMS tracking error [deg], mean RMS torque increment [N m]; a trial
# failed on divergence or with the torque at the hardware limit on more than 1 % of steps.
# Pick: on each controller's Pareto front, the trial with the lowest J of eq. (39) (metric.*, fixed).
# tdc: trial 146, RMS error 0.04078 deg, RMS du 0.0984 N m, J 0.164
# tsmc: trial 217, RMS error 0.02453 deg, RMS du 0.1056 N m, J 0.1893
# impc: trial 74, RMS error 0.08262 deg, RMS du 0.02714 N m, J 0.04633
impc:
  gbar: [98.64356426864389, 67.99901207000097, 58.83886030204961]
  q_weights: [4769.410559479238, 0.3335099042884386, 50.0, 1.0]
  r_weights: [60.02101912657409, 27.45059223132423, 171.8187942882803]
preset: tuned
tdc:
  gbar: [276.5428955974595, 274.01210619643825, 197.96979220357483]
  omega_n: 32.884639330852785
  zeta: 0.8104834763227393
tsmc:
  alpha: 0.4738271266394434
  epsilon: [0.14012211490236415, 0.0012807231185842196, 0.06605998636787956]
  gbar: [284.2538223866499, 253.11729631252496, 189.79427461622606]
  law: inverse_decay
  omega_n: 19.064675654896615
  phi: 618.4281683179175
  zeta: 1.7132303063277365
