"""Benchmarks of harvest_plan: planner sweeps, OMPL benchmark logs, tables and plots.

The planner benchmark (``python -m benchmarks.runner`` or ``harvest-plan bench``) is split by job:

- :mod:`benchmarks.records` — one :class:`~benchmarks.records.RunRecord` per run, JSONL/JSON/CSV.
- :mod:`benchmarks.runner` — the sweep: problems × planners × seeds over processes or Ray.
- :mod:`benchmarks.harvest_backend` — the harvest_plan backend workers plan with, and the
  problem sources (reference-like targets, the standard set, JSON problem files).
- :mod:`benchmarks.ompl_log` — OMPL benchmark log files and ``ompl_benchmark_statistics``.
- :mod:`benchmarks.report_table` — the reference paper's Table 3 shape (median and p95).
- :mod:`benchmarks.plots` — box plots of planning and execution time per planner.
- :mod:`benchmarks.peer_python_ompl` — the peer: PyPI ``ompl`` planners with a Python
  Pinocchio/Coal collision callback, always in its own interpreter.
"""
