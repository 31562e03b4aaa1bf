"""Diagnostics: measurements behind defaults and checks, not targets (README.md lists them)."""
