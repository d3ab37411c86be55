# @package _global_
# Tuned presets of robot=default: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-15 at commit 552a880096 (tdc, tsmc, impc trials) and 0846f904b2 (ctc trials); presets written from those studies by --collect-only; Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 250, 'tdc': 224, 'tsmc': 189}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 222, RMS error 0.03438 deg, RMS du 0.08077 N m, J 0.1184
# tsmc: trial 236, RMS error 0.02694 deg, RMS du 0.0918 N m, J 0.1375
# impc: trial 136, RMS error 0.03703 deg, RMS du 0.03217 N m, J 0.0319
# ctc: trial 120, RMS error 0.02228 deg, RMS du 0.03975 N m, J 0.03432
ctc: {omega_n: 8.675273421544606, zeta: 0.46511070753623673}
impc:
  gbar: [152.76266390122132, 257.83010864110247, 211.45966314589745]
  q_weights: [23081.35564832841, 4.10346151838102, 50.0, 1.0]
  r_weights: [34.13829945881936, 198.77581994620877, 372.47614704104916]
preset: tuned
tdc:
  gbar: [291.9066301718547, 293.65558200007837, 280.0446395917426]
  omega_n: 45.948013566348884
  zeta: 0.4284513110873306
tsmc:
  alpha: 8651.088585223948
  epsilon: [0.0025093459161366, 0.006301488065227166, 0.0030760094842810183]
  gbar: [274.92257811286225, 272.374413088768, 292.379114311459]
  law: constant_decay
  omega_n: 11.531385765129697
  phi: 2697.3176659474516
  zeta: 0.6045673705838661
