"""``python -m impc_bench.regress``: the command line of ``impc_bench.study.regress`` (kept at the top level)."""

import sys

from impc_bench.study.regress import main

if __name__ == "__main__":
    sys.exit(main())
