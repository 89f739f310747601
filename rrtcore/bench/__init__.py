"""Benchmarks of the planners: ``python -m rrtcore.bench.suite``, ``sapling bench`` (:mod:`rrtcore.bench.cli`)."""

__all__: list[str] = []
