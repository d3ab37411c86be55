# @package _global_
# controller=ctc runs computed torque alone, in any scenario (impc_bench/controllers/ctc.py): its own
# MuJoCo model of the robot, ctc.model=nominal (default) or plant (the oracle)
controllers: [ctc]
