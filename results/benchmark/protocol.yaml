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
