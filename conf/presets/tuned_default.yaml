# @package _global_
# Tuned presets of robot=default: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-24 at commit 16782b3e5f (dirty tree); Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 250, 'tdc': 223, 'tsmc': 188}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 236, RMS error 0.07831 deg, RMS du 0.08029 N m, J 0.1182
# tsmc: trial 245, RMS error 0.006801 deg, RMS du 0.2715 N m, J 1.2
# impc: trial 62, RMS error 0.04403 deg, RMS du 0.03993 N m, J 0.04081
# ctc: trial 88, RMS error 0.004093 deg, RMS du 0.03975 N m, J 0.0325
ctc: {omega_n: 7.8743683790241725, zeta: 0.40138729587512423}
impc:
  gbar: [185.84055827240311, 133.28395118775387, 76.52370642979336]
  q_weights: [9627.452430818455, 3.091605808099299, 50.0, 1.0]
  r_weights: [16.16447936000875, 27.059220132345285, 246.13982895954632]
preset: tuned
tdc:
  gbar: [286.59596066170764, 271.18670438477034, 285.66988758985343]
  omega_n: 23.926749181829074
  zeta: 0.8981383107569979
tsmc:
  alpha: 261.5861415287455
  epsilon: [0.002147759186915118, 0.00022759507445071995, 0.0003917939373683762]
  gbar: [74.04605458734453, 91.17165471092495, 166.27917766380017]
  law: constant_decay
  omega_n: 44.372030765627244
  phi: 116.42328000213271
  zeta: 1.968456129708158
