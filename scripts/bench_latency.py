"""Kept for a checkout's habits: the same as `impc-bench bench-latency` (impc_bench/commands/bench_latency.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench-latency", *sys.argv[1:]]))
