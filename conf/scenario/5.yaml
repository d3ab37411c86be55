# Table I, Scenario 5: tightened position and input constraints (Fig. 9)
name: "5"
description: "IMPC; 1.1 rad, 2 rad/s, 2 N m"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: [torque, position]
limits: {position: 1.1, velocity: 2.0, torque: 2.0}
