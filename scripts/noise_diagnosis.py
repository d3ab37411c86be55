"""Kept for a checkout's habits: the same as `impc-bench noise-diagnosis` (impc_bench/commands/noise_diagnosis.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["noise-diagnosis", *sys.argv[1:]]))
