"""Kept for a checkout's habits: the same as `impc-bench elastic-check` (impc_bench/commands/elastic_check.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["elastic-check", *sys.argv[1:]]))
