"""Benchmarks: reproducible measurements written to benchmarks/results/."""
