"""``python -m impc_bench.aggregate``: the command line of ``impc_bench.study.aggregate`` (kept at the top level)."""

import sys

from impc_bench.study.aggregate import main

if __name__ == "__main__":
    sys.exit(main())
