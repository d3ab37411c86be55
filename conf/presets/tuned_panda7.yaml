# @package _global_
# Tuned presets of robot=panda7: found by impc-bench tune (docs/tuning.md); selected by tuning=tuned.
# Found on 2026-12-15 at commit 552a880096 (tdc, tsmc, impc trials) and 0846f904b2 (ctc trials); presets written from those studies by --collect-only; Optuna 5.1.0 TPE (multi-objective, multivariate, Trial.set_constraint; 30 startup trials), seed 0 (worker i: seed + i).
# Budget per controller: 250 trials; episode: Scenario 1, 10 s; trials {'ctc': 250, 'impc': 250, 'tdc': 250, 'tsmc': 250}, feasible {'ctc': 250, 'impc': 222, 'tdc': 215, 'tsmc': 182}.
# Objectives (both minimised): rms_error_mean_deg, rms_delta_u_mean. Constraint: no divergence or run error, torque at the hardware limit on at most 1% of steps.
# Pick: on each controller's feasible Pareto front, the trial with the lowest J of eq. (39) (metric.*).
# tdc: trial 239, RMS error 0.02249 deg, RMS du 0.1084 N m, J 0.5444
# tsmc: trial 190, RMS error 0.007747 deg, RMS du 0.2237 N m, J 2.029
# impc: trial 183, RMS error 0.1646 deg, RMS du 0.052 N m, J 0.2636
# ctc: trial 219, RMS error 0.07147 deg, RMS du 0.04605 N m, J 0.2022
ctc: {omega_n: 2.078248212704288, zeta: 0.40389952570038523}
impc:
  gbar: [77.65033062626495, 3.3317494478113345, 89.66240781491717, 54.910329802151054,
    216.07040969256838, 58.82568917658796, 218.65462908653856]
  q_weights: [85.78898376866185, 2.4959263705682466, 50.0, 1.0]
  r_weights: [23.69263659283181, 1.6079319972651849, 15.137534594446045, 27.38665291993319,
    0.423029028846082, 102.78378594929, 101.31359001746263]
preset: tuned
tdc:
  gbar: [106.76086488555426, 63.9670252652326, 64.44225882958884, 69.66539609489995,
    89.36920857612452, 251.9749453017666, 264.91965537005734]
  omega_n: 19.703994090440865
  zeta: 1.901020774066712
tsmc:
  alpha: 0.02959646568660593
  epsilon: [1.3719764777630645, 2.350367650702312, 0.015815211609257116, 1.113806197937475,
    2.1496741466919453, 0.018946474229244586, 1.679262805516112]
  gbar: [28.150662949927067, 60.26382930974108, 24.993436755862135, 41.34816124009454,
    67.44506059295297, 51.284120472516776, 85.0317918946262]
  law: inverse_decay
  omega_n: 24.633947074532372
  phi: 94.11723023411813
  zeta: 1.702375404925881
