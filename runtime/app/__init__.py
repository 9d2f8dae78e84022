"""The command line (`vehicle-eom`) and the benchmarks: thin layers over the Python API."""
