"""`lf-bench`'s benchmarks: throughput side by side with peers and limits (`command.py` is its command line)."""
