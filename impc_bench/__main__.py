from impc_bench.app import cli

if __name__ == "__main__":
    cli()
