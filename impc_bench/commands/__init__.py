"""The studies as subcommands of ``impc-bench`` (impc_bench/cli.py): each module has ``main(argv) -> int``."""
