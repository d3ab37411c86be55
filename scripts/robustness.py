"""Kept for a checkout's habits: the same as `impc-bench robustness` (impc_bench/commands/robustness.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["robustness", *sys.argv[1:]]))
