from impc_bench.app import main

if __name__ == "__main__":
    main()
