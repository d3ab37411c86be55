# @package _global_
# robot=arm3dof_calibrated: a CALIBRATED arm, not a physically sourced one. Written by
# `impc-bench calibrate`
# (impc_bench/study/calibration.py): Optuna 5.1.0 TPE, seed 0, 300 trials, 5 s Scenario-1 episodes at
# the paper presets, minimising the sum of squared log ratios to Table II's TDC and IMPC rows (3 RMS + J
# each; TSMC and everything else held out). Bounds (the plant space, impc_bench/study/plant_space.py):
#   coulomb_1: [0.5, 2] (log): joint-1 Coulomb friction x the published small-arm value (1.3 N m): harmonic-drive friction varies about 2x with lubricant temperature and load (Harmonic Drive catalogue, no-load running torque curves)
#   coulomb_2: [0.5, 2] (log): joint-2 Coulomb friction x 1.5 N m, as joint 1
#   coulomb_3: [0.5, 2] (log): joint-3 Coulomb friction x 0.5 N m, as joint 1
#   viscous: [0.5, 2] (log): viscous friction of every joint x the published values, as Coulomb
#   rotor_inertia: [0.8, 1.25] (log): reflected rotor inertia x the catalogue rotor's: the gear's input inertia and the motor variant add up to about 25 %
#   gear_stiffness: [0.3, 20] (log): gear stiffness x the RSF-B catalogue values: a planetary gearhead of the same size is about 3x softer; x20 is nearly rigid
#   current_loop_hz: [300, 5000] (log): current-loop bandwidth of a small DC-motor servo amplifier
#   io_latency_steps: [0, 6] (int): I/O latency of a PCI card: 0-750 us (0.125 ms physics steps)
#   encoder_counts: [2000, 8000] (choice): 2000 counts per motor revolution (the paper) read x1 or in quadrature x4
#   noise_counts: [0, 1] (linear): encoder noise, standard deviation in counts (0 = ideal)
# Fitted values:
#   coulomb_1 = 1.10933
#   coulomb_2 = 1.86551
#   coulomb_3 = 0.916201
#   viscous = 1.8206
#   rotor_inertia = 0.986379
#   gear_stiffness = 19.6193
#   current_loop_hz = 832.205
#   io_latency_steps = 0
#   encoder_counts = 2000
#   noise_counts = 0.056553
# Misfit 59.73 (goal <= 1.0); per quantity (squared log ratio, ours vs paper):
#   tdc rms_1: 90.49 vs 2.38 -> 13.2
#   tdc rms_2: 190 vs 1.5 -> 23.4
#   tdc rms_3: 4.883 vs 8.56 -> 0.315
#   tdc J: 137.8 vs 16.2475 -> 4.57
#   impc rms_1: 5.895 vs 1.17 -> 2.62
#   impc rms_2: 22.32 vs 0.68 -> 12.2
#   impc rms_3: 1.076 vs 3.93 -> 1.68
#   impc J: 0.9196 vs 3.3716 -> 1.69
defaults:
  - arm3dof_elastic
robot:
  name: arm3dof_calibrated
  coulomb_scale: [1.10933, 1.86551, 0.916201]
  viscous_scale: 1.8206
  rotor_inertia_scale: 0.986379
  transmission:
    stiffness: [92210.7, 66705.6, 19619.3]
sensor:
  encoder_counts_per_rev: 2000
  noise_counts: 0.056553
plant:
  current_loop_hz: 832.205
  io_latency_steps: 0
