# The default protocol on the paper's arm only (impc-bench benchmark --protocol paper_arm).
name: paper_arm
robots: [default]
controllers: [impc, tdc, tsmc, ctc]
budget: {trials: 250, startup_trials: 30, seed: 0}
objectives: [rms_error_mean_deg, rms_delta_u_mean]
max_saturated_fraction: 0.01
pick: min_cost_J
train:
  duration: 5.0
  sensing: {sensor.noise_counts: 0}
  references: [{family: cosine}, {family: multisine, seed: 1}]
test:
  duration: 10.0
  sensing: [{sensor.noise_counts: 0}, {sensor.noise_counts: 1}]
  references: [{family: multisine, seed: 11}, {family: multisine, seed: 12}, {family: multisine, seed: 13},
               {family: waypoints, seed: 21}, {family: waypoints, seed: 22}, {family: waypoints, seed: 23}]
