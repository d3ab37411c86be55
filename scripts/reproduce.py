"""Kept for a checkout's habits: the same as `impc-bench reproduce` (impc_bench/commands/reproduce.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
