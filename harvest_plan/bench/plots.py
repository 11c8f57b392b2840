"""Box plots of a sweep: planning time (PathPlan) and execution time (Harvest), per target.

Drawn with matplotlib's Agg backend (no screen needed) to PNG files. Each target (the report's
problem group: ``target1`` …, ``standard``) gets one group of boxes, one box per planner in a
fixed colour, the peer column (PyPI ``ompl`` planners, labels ``py-<name>``) hatched beside
harvest_plan's planners; a planner that has no run on a target leaves a gap. Planning time
(PathPlan = the solve call + path simplification) is plotted on a log axis over every run (a
failed run sits at the time it spent); execution time over the runs that returned a path. The
``solved/runs`` count of each box is written under it. Whiskers span p5–p95.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from harvest_plan.bench.problem import PEER_PREFIX
from harvest_plan.bench.records import RunRecord

__all__ = ["box_plots"]

_PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def box_plots(
    records: Iterable[RunRecord],
    out_dir: Path | str,
    *,
    planners: Sequence[str] | None = None,
    title: str = "",
) -> list[Path]:
    """Write ``planning_time.png`` and ``execution_time.png`` under ``out_dir``.

    Args:
        records: Runs of a sweep (any number of targets).
        out_dir: Folder for the PNG files (created).
        planners: Box order within each target (default: first-seen order); peers
            (``py-<name>``) are drawn hatched.
        title: Prefix of both figure titles.

    Returns:
        The two PNG paths.

    Raises:
        ValueError: No runs were given.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    recs = list(records)
    if not recs:
        raise ValueError("no runs to plot")
    names = list(planners) if planners is not None else list(dict.fromkeys(r.planner for r in recs))
    targets = list(dict.fromkeys(r.target for r in recs))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    colour = {p: _PALETTE[i % len(_PALETTE)] for i, p in enumerate(names)}
    specs: list[tuple[str, str, Callable[[RunRecord], float], Callable[[RunRecord], bool], bool]]
    specs = [
        (
            "planning_time.png",
            "PathPlan: planning + simplification [s]",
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
    n = len(names)
    width = 0.8 / n
    paths: list[Path] = []
    for filename, ylabel, value, keep, log in specs:
        fig, ax = plt.subplots(figsize=(max(5.0, 0.55 * n * len(targets) + 2.5), 5.0))
        for ti, target in enumerate(targets):
            for pi, p in enumerate(names):
                runs = [r for r in recs if r.target == target and r.planner == p]
                if not runs:
                    continue
                vals = [value(r) for r in runs if keep(r)]
                vals = [v for v in vals if math.isfinite(v) and (v > 0 or not log)]
                pos = ti + (pi - (n - 1) / 2) * width
                if vals:
                    bp = ax.boxplot(
                        [vals],
                        positions=[pos],
                        widths=0.85 * width,
                        whis=(5, 95),
                        showfliers=True,
                        patch_artist=True,
                        manage_ticks=False,
                    )
                    for box in bp["boxes"]:
                        box.set_facecolor(colour[p])
                        box.set_alpha(0.75)
                        if p.startswith(PEER_PREFIX):
                            box.set_hatch("//")
                    for med in bp["medians"]:
                        med.set_color("black")
                n_ok = sum(1 for r in runs if r.has_path)
                ax.annotate(
                    f"{n_ok}/{len(runs)}",
                    (pos, 0.0),
                    xycoords=("data", "axes fraction"),
                    xytext=(0, 3),
                    textcoords="offset points",
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    rotation=90,
                )
        ax.set_xticks(range(len(targets)), targets)
        ax.set_xlim(-0.5, len(targets) - 0.5)
        for ti in range(1, len(targets)):
            ax.axvline(ti - 0.5, color="0.85", lw=0.8)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_xlabel("target (numbers: solved/runs)")
        ax.set_title(
            f"{title} {ylabel.split(':')[0]} per target (whiskers p5–p95)".strip(), fontsize=11
        )
        ax.grid(True, axis="y", alpha=0.3)
        handles = [
            Patch(
                facecolor=colour[p],
                alpha=0.75,
                hatch="//" if p.startswith(PEER_PREFIX) else None,
                label=p + (" (peer)" if p.startswith(PEER_PREFIX) else ""),
            )
            for p in names
        ]
        ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        fig.tight_layout()
        path = out / filename
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
