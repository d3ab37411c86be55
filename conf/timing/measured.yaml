# timing=measured: a command acts after the controller's step time, the CPU time of its thread
# (time.thread_time_ns), rounded up to physics steps; a step longer than ts is a deadline miss and the
# actuator holds the previous command meanwhile. impc_bench/sim/timing.py
mode: measured
