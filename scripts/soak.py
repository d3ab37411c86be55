"""Kept for a checkout's habits: the same as `impc-bench soak` (impc_bench/commands/soak.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["soak", *sys.argv[1:]]))
