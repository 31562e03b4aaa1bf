"""The cached, resumable graph of stages: plan, run, store, publish (docs/architecture.md)."""
