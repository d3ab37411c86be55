"""Kept for a checkout's habits: the same as `impc-bench check-integrator` (impc_bench/commands/check_integrator.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["check-integrator", *sys.argv[1:]]))
