"""`lf-bench`'s benchmarks (lf_torchrl/bench.py is its command line)."""
