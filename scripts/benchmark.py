"""Kept for a checkout's habits: the same as `impc-bench benchmark` (impc_bench/commands/benchmark.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["benchmark", *sys.argv[1:]]))
