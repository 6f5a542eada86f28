"""Benchmarks, run with `python -m bench` (or `make bench`).

Each prints its figure and a ratio to a baseline measured in the same run.
"""
