"""Reusable synthetic inputs for tests and benchmarks."""
