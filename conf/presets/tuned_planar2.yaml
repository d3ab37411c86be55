# @package _global_
# Tuned presets of robot=planar2: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-15 at commit 552a880096 (tdc, tsmc, impc trials) and 0846f904b2 (ctc trials); presets written from those studies by --collect-only; Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 250, 'tdc': 225, 'tsmc': 217}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 191, RMS error 0.008332 deg, RMS du 0.009773 N m, J 0.00115
# tsmc: trial 192, RMS error 0.003556 deg, RMS du 0.01029 N m, J 0.00129
# impc: trial 224, RMS error 0.002736 deg, RMS du 0.005182 N m, J 0.0005197
# ctc: trial 88, RMS error 0.003239 deg, RMS du 0.004634 N m, J 0.0002925
ctc: {omega_n: 11.541992193738523, zeta: 0.40733212207402003}
impc:
  gbar: [286.55614949153556, 268.417634505755]
  q_weights: [5664.963006213845, 0.3580713791352023, 50.0, 1.0]
  r_weights: [1.1986166720526645, 23.96791643171117]
preset: tuned
tdc:
  gbar: [298.04603676822137, 299.33664546269745]
  omega_n: 27.93908018437939
  zeta: 1.6944936663118502
tsmc:
  alpha: 0.047484220327858755
  epsilon: [0.022639793389233175, 1.5241835347811103]
  gbar: [287.83162331106035, 281.3259474403514]
  law: inverse_decay
  omega_n: 48.97622593422386
  phi: 276.257987653401
  zeta: 0.9971619157978371
