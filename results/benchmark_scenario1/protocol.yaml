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
test:
- multisine:11
- multisine:12
- multisine:13
- waypoints:21
- waypoints:22
- waypoints:23
train_duration: 5.0
test_duration: 10.0
test_sensing:
- sensor.noise_counts=0
- sensor.noise_counts=1
timing: ideal
scenarios:
- '1'
limit_rule: hardware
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
