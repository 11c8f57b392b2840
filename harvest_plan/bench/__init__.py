"""Benchmarks of harvest_plan: planner sweeps, OMPL benchmark logs, tables and plots.

The planner benchmark (``python -m harvest_plan.bench.runner`` or ``harvest-plan bench``) is split
by job:

- :mod:`harvest_plan.bench.records` — one :class:`~harvest_plan.bench.records.RunRecord` per run,
JSONL/JSON/CSV.
- :mod:`harvest_plan.bench.runner` — the sweep: problems × planners × seeds over processes or Ray.
- :mod:`harvest_plan.bench.harvest_backend` — the harvest_plan backend workers plan with, and the
  problem sources (reference-like targets, the standard set, JSON problem files).
- :mod:`harvest_plan.bench.ompl_log` — OMPL benchmark log files and ``ompl_benchmark_statistics``.
- :mod:`harvest_plan.bench.report_table` — the reference paper's Table 3 shape (median and p95).
- :mod:`harvest_plan.bench.plots` — box plots of planning and execution time per planner.
- :mod:`harvest_plan.bench.peer_python_ompl` — the peer: PyPI ``ompl`` planners with a Python
  Pinocchio/Coal collision callback, always in its own interpreter.
"""
