name: default
quick: false
file: conf/protocol/default.yaml
robots:
- default
- planar2
- panda7
controllers:
- impc
- tdc
- tsmc
- ctc
trials: 250
batch: 1
train:
- cosine
- multisine:1
- s3/cosine
- s3/multisine:1
- s4/cosine
- s4/multisine:1
- s5/cosine
- s5/multisine:1
test:
- multisine:11
- multisine:12
- multisine:13
- waypoints:21
- waypoints:22
- waypoints:23
- s3/multisine:11
- s3/multisine:12
- s3/multisine:13
- s3/waypoints:21
- s3/waypoints:22
- s3/waypoints:23
- s4/multisine:11
- s4/multisine:12
- s4/multisine:13
- s4/waypoints:21
- s4/waypoints:22
- s4/waypoints:23
- s5/multisine:11
- s5/multisine:12
- s5/multisine:13
- s5/waypoints:21
- s5/waypoints:22
- s5/waypoints:23
train_duration: 5.0
test_duration: 10.0
test_sensing:
- sensor.noise_counts=0
- sensor.noise_counts=1
timing: measured
scenarios:
- '1'
- '3'
- '4'
- '5'
limit_rule: scenario
plant:
  physics_dt: 0.000125
  integrator: RK4
  friction_regularization: 0.5
  current_loop_hz: 0.0
  io_latency_steps: 0
  warmstart: period
  divergence_position: 3.5
  divergence_velocity: 30.0
  actuation_delay: 0
