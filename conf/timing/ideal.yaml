# timing=ideal (the default): a command acts at the control instant whose measurements it used, whatever
# the controller's step took (the paper's simulation practice). impc_bench/sim/timing.py
mode: ideal
