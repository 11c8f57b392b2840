"""Box plots of a sweep: planning time (PathPlan) and execution time (Harvest) per planner.

Drawn with matplotlib's Agg backend (no screen needed) to PNG files. Planning time is plotted on
a log axis over every run (failed runs sit at the time they spent); execution time over the runs
that returned a path, with the solved count in each tick label.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from harvest_plan.bench.records import RunRecord

__all__ = ["box_plots"]


def box_plots(
    records: Iterable[RunRecord],
    out_dir: Path | str,
    *,
    planners: Sequence[str] | None = None,
    title: str = "",
) -> list[Path]:
    """Write ``planning_time.png`` and ``execution_time.png`` under ``out_dir``.

    Args:
        records: Runs of a sweep (all targets pooled).
        out_dir: Folder for the PNG files (created).
        planners: Box order (default: first-seen order).
        title: Prefix of both figure titles.

    Returns:
        The two PNG paths.

    Raises:
        ValueError: No runs were given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = list(records)
    if not recs:
        raise ValueError("no runs to plot")
    names = list(planners) if planners is not None else list(dict.fromkeys(r.planner for r in recs))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    specs = [
        (
            "planning_time.png",
            "PathPlan: planning + simplification time [s]",
            lambda r: r.path_plan_s,
            lambda r: True,
            True,
        ),
        (
            "execution_time.png",
            "Harvest: execution time after time-parameterisation [s]",
            lambda r: r.execution_time_s,
            lambda r: r.has_path,
            False,
        ),
    ]
    paths: list[Path] = []
    for filename, ylabel, value, keep, log in specs:
        data, labels = [], []
        for p in names:
            vals = [value(r) for r in recs if r.planner == p and keep(r)]
            vals = [v for v in vals if math.isfinite(v)]
            n_runs = sum(1 for r in recs if r.planner == p)
            data.append(vals if vals else [math.nan])
            labels.append(f"{p}\n{len(vals)}/{n_runs}")
        fig, ax = plt.subplots(figsize=(1.3 * len(names) + 2.5, 4.5))
        ax.boxplot(data, whis=(5, 95), showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), labels)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title} {ylabel.split(':')[0]} (whiskers p5–p95)".strip())
        ax.grid(True, axis="y", alpha=0.3)
        fig.tight_layout()
        path = out / filename
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
