"""Kept for a checkout's habits: the same as `impc-bench tune` (impc_bench/commands/tune.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["tune", *sys.argv[1:]]))
