# @package _global_
# robot=panda7: the Franka Emika Panda, 7 joints (models/panda7.xml: every number's source in its
# header). Its own defaults, all overridable. The controllers' arm-independent settings stay the
# paper's (omega_n = 8 rad/s, zeta = 1, Q, R = 5 per joint).
robot:
  model_path: panda7.xml
  # Scenario-1 limits: Franka's published joint limits (franka_description robots/panda/
  # joint_limits.yaml). The benchmark's limits are symmetric (|q_i| <= p_i, as Table I's); joints 4
  # ([-3.0718, -0.0698]) and 6 ([-0.0175, 3.7525]) are one-sided, so p_i = max(|min_i|, |max_i|)
  # and the reference below stays inside the real, one-sided ranges. Scenarios 2-5 are derived
  # from these (impc_bench/sim/scenarios.py).
  limits:
    position: [2.8973, 1.7628, 2.8973, 3.0718, 2.8973, 3.7525, 2.8973]
    velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
    torque: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
plant:
  divergence_position: 4.0  # joint 6 may legally reach 3.7525 rad
sensor:
  # Franka does not publish its joint encoders (nor Gaz et al.): we assume 19-bit absolute encoders
  # on the link side (524288 counts per revolution, 12 urad), the class such torque-controlled arms
  # carry; no gear between encoder and link here.
  encoder_counts_per_rev: 524288
  gear_ratio: 1.0
reference:
  # Offsets: Franka's "ready" pose [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4] (franka_ros / libfranka
  # examples' start pose), where the arm is far from every limit and singularity. Amplitudes:
  # peaks 0.6-1.2 rad of travel and 0.38-0.75 rad/s, a third of the velocity limits and under a
  # quarter of the torque limits (inverse dynamics: joint 4 needs 18.9 of 87 N m).
  offset: [0.0, -0.7853981634, 0.0, -2.3561944902, 0.0, 1.5707963268, 0.7853981634]
  amplitude: [0.4, 0.3, 0.4, 0.4, 0.5, 0.4, 0.6]
  period: 5.0
# gbar: the paper's procedure (Section V-A) on this arm, `impc-bench tune-gbar --robot panda7
# --controllers tdc,tsmc,impc --duration 30` (354 s; results/gbar_tuning_panda7*.csv). Step 1 is the
# Remark-1 start computed from the model (impc_bench/sim/remark1.py): gbar_i = 1 / (0.2288 M_ii(q0)) =
# [8.55, 2.92, 4.71, 5.21, 102.0, 91.92, 219.55], the largest such scaling that keeps every eigenvalue of
# I - M^-1(q) gbar^-1 inside the unit circle along the reference (0.940; M^-1 diag(M) spans
# 0.26-8.4 there: the Panda's strong coupling). Step 2 lowers one joint at a time, in order, each
# keeping the values found before it, until the response turns noisy or any joint saturates; 30 s
# episodes, as long as Scenario 1's (with 10 s the set it found saturated two joints by 30 s).
tdc:
  # TDC: joints 1, 3, 4, 5, 6 stop on saturation, 7 on noise, 2 at the grid's end (1.1)
  gbar: [7.27, 1.1, 4.71, 5.21, 102.0, 47.98, 31.23]
tsmc:
  # TSMC: already saturated at the start on every joint (its switching term: > 1 % of steps at the
  # limit over 30 s), so step 2 never moves: it keeps the start. Fragile: at the unrounded start
  # TSMC saturates; at these rounded values Scenario 1 does not (0 % of steps at the limit).
  gbar: &start [8.55, 2.92, 4.71, 5.21, 102.0, 91.92, 219.55]
  epsilon: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]   # above the 0.012 rad/s velocity quantum
impc:
  # IMPC: never noisy down to the grid's end (gbar ~ 1 on every joint), as on the paper's arm: the
  # procedure does not define IMPC's gbar, so it keeps step 1's value
  gbar: *start
  r_weights: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
metric:
  # the score's constants: the model's Remark-1 start, no controller's tuned value
  gbar: *start
  r_weights: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
