"""The simulation: the robot (``robot``), the plant (``plant``: MuJoCo, zero-order hold, encoder), the
references (``reference``), Scenarios 2-5 for any arm (``scenarios``), the incremental model the score
shares with IMPC (``incremental``), per-episode metrics (``metrics``), model analysis (``remark1``) and
the episode loop (``episode``: plant, reference and any object with the controller interface).

Layer: imports ``impc_bench.config`` and ``impc_bench.util`` only; never a controller.
"""
