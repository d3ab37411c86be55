"""Kept for a checkout's habits: the same as `impc-bench tune-gbar` (impc_bench/commands/tune_gbar.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["tune-gbar", *sys.argv[1:]]))
