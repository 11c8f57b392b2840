"""Benchmarks of harvest_plan: planner sweeps, OMPL benchmark logs, tables and plots.

The planner benchmark (``python -m harvest_plan.bench.runner``, ``harvest-plan bench``), by job:

- :mod:`harvest_plan.bench.records` — one ``RunRecord`` per run, as JSONL, JSON and CSV.
- :mod:`harvest_plan.bench.problem` — benchmark problems, a run's outcome, the backend protocol.
- :mod:`harvest_plan.bench.config` — sweep settings, batches, worker specs, a sweep's result.
- :mod:`harvest_plan.bench.sweep` — the resumable sweep (problems × planners × seeds).
- :mod:`harvest_plan.bench.worker` — a worker plans a batch and records each run.
- :mod:`harvest_plan.bench.executors` — batches in this process, a spawned pool, or Ray.
- :mod:`harvest_plan.bench.runner` — the command line (``harvest-plan bench``).
- :mod:`harvest_plan.bench.harvest_backend` — the harvest_plan backend workers plan with, and the
  problem sources (reference-like targets, the standard set, JSON problem files).
- :mod:`harvest_plan.bench.ompl_log` — OMPL benchmark log files and ``ompl_benchmark_statistics``.
- :mod:`harvest_plan.bench.report_table` — the reference paper's Table 3 shape (median and p95).
- :mod:`harvest_plan.bench.plots` — box plots of planning and execution time per planner.
- :mod:`harvest_plan.bench.peer_python_ompl` — the peer: PyPI ``ompl`` planners with a Python
  Pinocchio/Coal collision callback, always in its own interpreter.
"""
