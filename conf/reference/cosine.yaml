# reference=cosine (the default): the paper's reference, q_ref_i = offset_i + A_i (1 - cos(2 pi t / T)),
# with the robot's own offset, amplitude and period (conf/robot/); impc_bench/sim/reference.py.
family: cosine
