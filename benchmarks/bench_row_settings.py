"""Whole-row harvests over several seeds, for the settings compared in ``docs/tuning.md``.

Usage::

    .venv/bin/python -m benchmarks.bench_row_settings [--seeds 0 1 2] [--settings default]
        [--jobs 3] [--planning-time 0.5]

Each (setting, seed) runs ``run_row_demo`` (2.7 m row, perception targets, reproducible
planning time) in its own fresh process and prints one JSON record with the seed, harvested and
reachable fruit, contacts, makespan, bound and ratio; then one summary line per setting (mean
ratio, lowest harvest rate, total contacts). Settings:

- ``default``: the package defaults;
- ``no-rebalance``: ``ExecutiveParams.rebalance_moves=0``;
- ``no-replan``: ``ExecutiveParams.replan_around_upper=False``;
- ``kind-priors``: per-kind priors of the cycle cost (UR5 0.3/0.5 s, UR3 0.6/2.2 s);
- ``fast-prior``: ``CycleCostParams.prior_weight=1``;
- ``stop-overhead-5``, ``stop-overhead-10``: ``RowHarvestParams.stop_overhead_s`` 5 s, 10 s;
- ``horizon-1.5``: ``RowHarvestParams.horizon_m=1.5``;
- ``defer-wait-1.5``: ``ExecutiveParams.lower_defer_wait_s=1.5``;
- ``shortcuts-100``: ``ExecutiveParams.shortcut_iterations=100``;
- ``no-unseen``: ``RowHarvestParams.unseen_window_m=None`` (the map's fruit only);
- ``unseen-0.3``, ``unseen-0.5``: ``RowHarvestParams.unseen_window_m`` 0.3 m, 0.5 m;
- ``no-blob-spheres``: ``OccupancyParams.blob_spheres=False`` (the occupancy layer's boxes
  only).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from typing import Any

SETTINGS = (
    "default",
    "no-rebalance",
    "no-replan",
    "kind-priors",
    "fast-prior",
    "stop-overhead-5",
    "stop-overhead-10",
    "horizon-1.5",
    "defer-wait-1.5",
    "shortcuts-100",
    "no-unseen",
    "unseen-0.3",
    "unseen-0.5",
    "no-blob-spheres",
)


def run_one(setting: str, seed: int, planning_time_s: float) -> dict[str, Any]:
    """One row harvest; the record printed for it."""
    from harvest_plan.app.demo import RowDemoConfig, run_row_demo
    from harvest_plan.executive.cycle_cost import CycleCostParams
    from harvest_plan.executive.params import ExecutiveParams
    from harvest_plan.executive.row_params import RowHarvestParams

    ex = ExecutiveParams(planning_time_s=planning_time_s)
    rp = RowHarvestParams()
    if setting == "no-rebalance":
        ex = replace(ex, rebalance_moves=0)
    elif setting == "no-replan":
        ex = replace(ex, replan_around_upper=False)
    elif setting == "kind-priors":
        priors = {
            "upper": {"direct": 0.3, "planned": 0.5},
            "lower": {"direct": 0.6, "planned": 2.2},
        }
        rp = replace(rp, costs=CycleCostParams(prior_excess_s=priors))
    elif setting == "fast-prior":
        rp = replace(rp, costs=CycleCostParams(prior_weight=1.0))
    elif setting.startswith("stop-overhead-"):
        rp = replace(rp, stop_overhead_s=float(setting.rsplit("-", 1)[1]))
    elif setting == "horizon-1.5":
        rp = replace(rp, horizon_m=1.5)
    elif setting == "defer-wait-1.5":
        ex = replace(ex, lower_defer_wait_s=1.5)
    elif setting == "shortcuts-100":
        ex = replace(ex, shortcut_iterations=100)
    elif setting == "no-unseen":
        rp = replace(rp, unseen_window_m=None)
    elif setting.startswith("unseen-"):
        rp = replace(rp, unseen_window_m=float(setting.rsplit("-", 1)[1]))
    elif setting == "no-blob-spheres":
        assert rp.occupancy is not None
        rp = replace(rp, occupancy=replace(rp.occupancy, blob_spheres=False))
    elif setting != "default":
        raise ValueError(f"unknown setting {setting!r}; choose from {', '.join(SETTINGS)}")
    res = run_row_demo(
        RowDemoConfig(seed=seed, executive=ex, harvest=rp), out_dir=None, write_preview=False
    )
    r = res.report
    return {
        "setting": setting,
        "seed": seed,
        "planning_time_s": planning_time_s,
        "harvested": r.n_harvested,
        "reachable": r.n_reachable,
        "contacts": r.n_contacts,
        "makespan_s": round(r.makespan_s, 1),
        "bound_s": round(r.makespan_lower_bound_s, 1),
        "ratio": None if r.makespan_ratio is None else round(r.makespan_ratio, 3),
        "wall_s": round(r.wall_time_s, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--settings", nargs="+", default=["default"], choices=SETTINGS)
    parser.add_argument("--jobs", type=int, default=3)
    parser.add_argument("--planning-time", type=float, default=0.5)
    args = parser.parse_args()
    jobs = [(s, seed) for s in args.settings for seed in args.seeds]
    # Fresh interpreters (spawn), as the CLI runs each demo.
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
        futures = [pool.submit(run_one, s, seed, args.planning_time) for s, seed in jobs]
        records = []
        for f in futures:
            rec = f.result()
            records.append(rec)
            print(json.dumps(rec), flush=True)
    for s in args.settings:
        mine = [r for r in records if r["setting"] == s]
        ratios = [r["ratio"] for r in mine if r["ratio"] is not None]
        rates = [r["harvested"] / r["reachable"] for r in mine if r["reachable"]]
        print(
            f"{s}: seeds {[r['seed'] for r in mine]}, mean ratio "
            f"{sum(ratios) / len(ratios):.3f}, lowest harvest rate {min(rates):.1%}, "
            f"contacts {sum(r['contacts'] for r in mine)}"
        )


if __name__ == "__main__":
    main()
