"""Helpers shared by the benchmark scripts: timing, data paths, the artefact-root layout."""
