"""PFSurvey's benchmarks: accuracy/, speed/ and diagnostics/ scripts, and common/ helpers.

Run a script from the repository root as ``python -m benchmarks.<sub>.<name>`` (or
``python benchmarks/<sub>/<name>.py`` with the root on ``PYTHONPATH``); the index of every
script is in benchmarks/README.md (`benchmarks.common.index`).
"""
