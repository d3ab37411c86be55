# @package _global_
# The paper's parameters (Section V-A) for every controller: the schema's defaults
# (impc_bench/config/schema.py), nothing overridden. The default preset.
preset: paper
