# Table I, Scenario 3: tightened position constraint; joint 3's reference leaves it (Fig. 7)
name: "3"
description: "IMPC; 1.1 rad, 2 rad/s, 4 N m"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: [position]
limits: {position: 1.1, velocity: 2.0, torque: 4.0}
