"""Kept for a checkout's habits: the same as `impc-bench ctc-reference` (impc_bench/commands/ctc_reference.py)."""

import sys

from impc_bench.cli import main

if __name__ == "__main__":
    sys.exit(main(["ctc-reference", *sys.argv[1:]]))
