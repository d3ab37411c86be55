# Table I, Scenario 5: tightened position and input constraints (Fig. 9)
name: "5"
description: "IMPC; 1.1 rad, 2 rad/s, 2 N m"
controllers: [impc]
limits: {position: 1.1, velocity: 2.0, torque: 2.0}
