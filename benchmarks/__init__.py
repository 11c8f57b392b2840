"""Runnable benchmark scripts (``python -m benchmarks.bench_*``) over the installed package."""
