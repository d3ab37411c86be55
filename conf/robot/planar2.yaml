# @package _global_
# robot=planar2: the two-link vertical-plane sanity rig (models/planar2.xml, numbers explained in its
# header). Its own defaults, all overridable; the controllers' gains are the paper's where they do
# not depend on the arm (omega_n = 8 rad/s, zeta = 1, Q, R per joint).
robot:
  model_path: planar2.xml   # relative names are looked up in the package's models/ folder
  # Scenario-1 limits (Scenarios 2-5 are derived from them, impc_bench/sim/scenarios.py). Not a
  # published rig: +-2 rad keeps the links clear of the base; 2 rad/s, the paper arm's velocity
  # limit, is a fifth of a 1:100-geared small motor's no-load speed; 2.5 N m sits below the
  # rig's 3 N m hardware limit as the paper's 4 N m below its 5 N m.
  limits: {position: [2.0, 2.0], velocity: [2.0, 2.0], torque: [2.5, 2.5]}
sensor:
  # a 4096-line optical encoder on the motor read in quadrature (16384 counts per motor revolution),
  # behind the rig's 1:100 gears: 3.8 urad (a fine encoder: with the paper arm's 2000 counts the TDE's
  # acceleration quantum times gbar^-1 would be ~1.5 N m, half this rig's torque range)
  encoder_counts_per_rev: 16384
  gear_ratio: 100.0
reference:                  # reachable: peaks 0.8 and 0.6 rad, 1.0 and 0.75 rad/s, < 1 N m of gravity
  amplitude: [0.4, 0.3]
  offset: [0.0, 0.0]
  period: 5.0
# gbar_i = 1 / M_ii(q = 0) (joint-side inertias 0.047 and 0.0137 kg m^2, mj_fullM): then
# ||I - M^-1(q) gbar^-1||_2 <= 0.64 < 1 over the reference's range (Remark 1; tests/test_robots.py)
tdc: {gbar: [21.2, 73.2]}
tsmc:
  gbar: [21.2, 73.2]
  epsilon: [0.05, 0.05]     # above this rig's 0.0038 rad/s velocity quantum (the paper's eps is not)
impc:
  gbar: [21.2, 73.2]
  r_weights: [5.0, 5.0]
metric:
  gbar: [21.2, 73.2]
  r_weights: [5.0, 5.0]
