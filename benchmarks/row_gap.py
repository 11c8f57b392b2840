"""Where a row's makespan goes: per stop, the executed cycles and floors against the bound's.

Usage::

    .venv/bin/python -m benchmarks.row_gap --seed 1 [--planning-time 0.5]

Runs ``run_row_demo`` (2.7 m row, perception targets, reproducible planning time), then
solves the makespan bound's assignment (the harvested fruit, the stops visited, each
option's cycle floor; ``plan_stops`` with every visited stop open and no stop cost) and
prints per stop: the stop's time (arms working), the busier arm's executed cycle time, each
arm's executed cycle floors and the bound's. The sum of the busier arm's floors, executed
minus bound, is what the assignment costs; the stop times minus the executed floors is what
execution costs (cycles over their floors, waits, planning before the first cycle).
"""

from __future__ import annotations

import argparse
import json

from harvest_plan.app.demo import RowDemoConfig, run_row_demo
from harvest_plan.executive.backend import PlannerBackend
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.row_executive import RowHarvester
from harvest_plan.executive.stop_planner import plan_stops

ARMS = ("upper", "lower")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--planning-time", type=float, default=0.5)
    args = parser.parse_args()
    ex = ExecutiveParams(planning_time_s=args.planning_time)
    res = run_row_demo(
        RowDemoConfig(seed=args.seed, executive=ex), out_dir=None, write_preview=False
    )
    run, rep = res.run, res.report
    harvester = RowHarvester(
        run.robot, run.row, PlannerBackend(run.robot), run.params, run.row_params
    )
    options = harvester.bound_options(run)
    n = len(run.stops)
    bound = plan_stops(options, n, 0.0, forced_open=range(n))
    floor_of = {(k, o.stop, o.arm): o.cycle_s for k, opts in options.items() for o in opts}
    bound_load: dict[tuple[int, str], float] = {}
    for k, (s, a) in bound.assignment.items():
        bound_load[(s, a)] = bound_load.get((s, a), 0.0) + floor_of[(k, s, a)]
    exec_floor: dict[tuple[int, str], float] = {}
    for i, (s, a, _t, _name) in run.picked.items():
        exec_floor[(s, a)] = exec_floor.get((s, a), 0.0) + floor_of[(f"fruit_{i}", s, a)]
    exec_cycles: dict[tuple[int, str], float] = {}
    for st in run.stops:
        for _, hr in st.runs:
            for f in hr.report.fruits:
                if f.outcome == "harvested" and f.arm is not None:
                    key = (st.index, f.arm)
                    exec_cycles[key] = exec_cycles.get(key, 0.0) + f.cycle_s
    print("stop x_m | stop s | busier arm's cycles s | executed floors UR5/UR3 s | bound UR5/UR3 s")
    sums = {"stop": 0.0, "exec_floor": 0.0, "bound": 0.0}
    for st in run.stops:
        s = st.index
        dur = st.leave_s - st.work_start_s
        ef = [exec_floor.get((s, a), 0.0) for a in ARMS]
        bf = [bound_load.get((s, a), 0.0) for a in ARMS]
        ec = max(exec_cycles.get((s, a), 0.0) for a in ARMS)
        sums["stop"] += dur
        sums["exec_floor"] += max(ef)
        sums["bound"] += max(bf)
        print(
            f"{st.x_m:.2f} | {dur:.1f} | {ec:.1f} | {ef[0]:.1f} / {ef[1]:.1f} | "
            f"{bf[0]:.1f} / {bf[1]:.1f}"
        )
    record = {
        "seed": args.seed,
        "planning_time_s": args.planning_time,
        "makespan_s": round(rep.makespan_s, 1),
        "bound_s": round(rep.makespan_lower_bound_s, 1),
        "sum_stop_s": round(sums["stop"], 1),
        "sum_busier_executed_floors_s": round(sums["exec_floor"], 1),
        "sum_busier_bound_floors_s": round(sums["bound"], 1),
        "assignment_cost_s": round(sums["exec_floor"] - sums["bound"], 1),
        "execution_cost_s": round(sums["stop"] - sums["exec_floor"], 1),
    }
    print(json.dumps(record))


if __name__ == "__main__":
    main()
