"""Accuracy benchmarks: how close the outputs come to the truth (README.md lists them)."""
