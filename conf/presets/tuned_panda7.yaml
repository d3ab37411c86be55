# @package _global_
# Tuned presets of robot=panda7: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-24 at commit 16782b3e5f (dirty tree); Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 210, 'tdc': 217, 'tsmc': 196}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 234, RMS error 0.0898 deg, RMS du 0.09329 N m, J 0.4588
# tsmc: trial 243, RMS error 0.02456 deg, RMS du 0.2349 N m, J 2.709
# impc: trial 56, RMS error 0.07615 deg, RMS du 0.05799 N m, J 0.249
# ctc: trial 90, RMS error 0.0578 deg, RMS du 0.04602 N m, J 0.2
ctc: {omega_n: 2.0228102102839314, zeta: 0.4011087974974295}
impc:
  gbar: [5.618084896433046, 62.713499261701564, 138.83578906437648, 24.502501707020354,
    124.77372505207414, 98.20664863954329, 126.22261201442599]
  q_weights: [586.4873551130385, 1.0637273401543919, 50.0, 1.0]
  r_weights: [3.8321597384318644, 3.6501381379675695, 0.03098551394241598, 17.773378731913585,
    1.161754692779739, 43.923072755160504, 3.1764475909442527]
preset: tuned
tdc:
  gbar: [121.97226051362495, 103.19027747785563, 125.89535857247783, 74.78737121629196,
    269.2164970829211, 66.84598138384736, 242.01406117889928]
  omega_n: 11.579981358684957
  zeta: 1.548430178854842
tsmc:
  alpha: 0.10006565360791027
  epsilon: [2.090471172146659, 1.0887814760973225, 0.00020032153430655752, 0.00012767663800940956,
    0.0004076821705050586, 0.0010175215154669265, 2.3757305818133045]
  gbar: [33.812052544532435, 26.440617510025096, 17.841710554768962, 120.08206632294599,
    154.33654041557782, 40.165131810736646, 243.2508973478803]
  law: inverse_decay
  omega_n: 14.138830504339486
  phi: 1.4231301988442855
  zeta: 1.9176374551166384
