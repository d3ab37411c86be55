# @package _global_
# Tuned presets of robot=planar2: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-24 at commit 16782b3e5f (dirty tree); Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 250, 'tdc': 225, 'tsmc': 221}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 71, RMS error 0.008555 deg, RMS du 0.009834 N m, J 0.001184
# tsmc: trial 236, RMS error 0.002008 deg, RMS du 0.01055 N m, J 0.001239
# impc: trial 186, RMS error 0.005438 deg, RMS du 0.004742 N m, J 0.0006034
# ctc: trial 181, RMS error 0.002425 deg, RMS du 0.004602 N m, J 0.0002793
ctc: {omega_n: 8.178187638240951, zeta: 0.40699244581026295}
impc:
  gbar: [240.8993813445276, 106.63456597889984]
  q_weights: [3723.2015594641102, 0.11936025591955532, 50.0, 1.0]
  r_weights: [3.707595513757003, 43.17710268434701]
preset: tuned
tdc:
  gbar: [290.6864114302265, 296.31953046664745]
  omega_n: 27.373489307173273
  zeta: 1.6899553681313837
tsmc:
  alpha: 0.011995280472203813
  epsilon: [0.09609562996529526, 0.004133436091839647]
  gbar: [298.946585879394, 290.896008948858]
  law: constant_decay
  omega_n: 59.386338512621315
  phi: 12.258361140530555
  zeta: 1.7338978154032079
