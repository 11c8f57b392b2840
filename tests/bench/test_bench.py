"""Tests of the benchmark runner (benchmarks/): records, OMPL logs + statistics DB, table, plots,
process pool, resume, Ray, and the Python-OMPL peer.

The sweep tests plan with a deterministic stand-in backend defined here (never shipped), so they
check the machinery, not a planner; the peer tests plan for real with the PyPI ompl wheel in
child interpreters.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import sqlite3
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

_ROOT = Path(__file__).resolve().parents[2]
if importlib.util.find_spec("benchmarks") is None:  # benchmarks/ lives beside the package
    sys.path.insert(0, str(_ROOT))

from records_support import make_record  # noqa: E402

from harvest_plan.bench.config import SweepConfig  # noqa: E402
from harvest_plan.bench.ompl_log import run_benchmark_statistics, write_ompl_logs  # noqa: E402
from harvest_plan.bench.peer_python_ompl import PeerProblem, run_peer  # noqa: E402
from harvest_plan.bench.plots import box_plots  # noqa: E402
from harvest_plan.bench.problem import BenchProblem, PlanOutcome  # noqa: E402
from harvest_plan.bench.records import RunRecord, RunStore, read_csv, write_csv  # noqa: E402
from harvest_plan.bench.report_table import format_table, summarise  # noqa: E402
from harvest_plan.bench.sweep import plan_batches, run_sweep  # noqa: E402

# ---------------------------------------------------------------------------------------------
# A deterministic stand-in backend (importable by spawned workers and Ray workers by module name).


class StandInBackend:
    """Plans nothing: returns a seeded random polyline from start to goal."""

    name = "standin"

    def plan(self, problem, planner, seed, time_limit_s, params, collision):
        if planner == "Raising":
            raise RuntimeError("stand-in planner failure")
        if planner == "Crashing":  # a native crash takes the worker process down
            import os

            os._exit(3)
        if planner == "Sleeping":  # says which process it is, then plans for a long time
            import os
            import time

            Path(params["pid_dir"], f"{os.getpid()}.pid").touch()
            time.sleep(float(params["sleep_s"]))
        rng = np.random.default_rng([seed, zlib.crc32(f"{problem.name}/{planner}".encode())])
        if planner == "Failing":
            return PlanOutcome("failed", "Timeout", None, planning_time_s=time_limit_s)
        start, goal = np.asarray(problem.start), np.asarray(problem.goal)
        n_mid = int(rng.integers(0, 4))
        t = np.sort(rng.uniform(0.1, 0.9, n_mid))
        mids = start + t[:, None] * (goal - start) + rng.normal(0, 0.2, (n_mid, len(start)))
        path = np.vstack([start, mids, goal])
        scale = 1.0 + float(params.get("slowdown", 0.0))
        return PlanOutcome(
            status="solved",
            planner_status="Exact solution",
            path=path,
            planning_time_s=scale * float(rng.uniform(0.001, 0.02)),
            simplify_time_s=float(rng.uniform(0.0, 0.002)),
            cost=float(rng.uniform(0, 1)),
            n_checks=int(rng.integers(10, 1000)),
            validated=True,
        )

    def joint_limits(self, problem):
        dof = len(problem.start)
        return np.full(dof, 1.5), np.full(dof, 3.0)

    def peer_problem(self, problem):
        return PeerProblem.from_dict(problem.extra["peer"])

    def simplify_time_limit_s(self):
        return 0.05

    def path_clearance_m(self, problem, path):
        return float(np.min(np.linalg.norm(path, axis=1)))

    def position_limits(self, problem):
        dof = len(problem.start)
        return np.full(dof, -np.pi), np.full(dof, np.pi)

    def samples_free(self, problem, qs):
        return bool(np.all(np.abs(qs) <= FREE_BOX_RAD))  # free space: a box around 0


FREE_BOX_RAD = 1.1


BACKEND = f"{__name__}:StandInBackend"


def _problems(n=3, dof=3, target="standard"):
    rng = np.random.default_rng(7)
    return [
        BenchProblem(
            name=f"p{i}",
            target=target if i else "target1",
            joints="arm",
            scene=None,
            start=rng.uniform(-1, 1, dof),
            goal=rng.uniform(-1, 1, dof),
            extra={"n_fruit": 30 + i},
        )
        for i in range(n)
    ]


def _timeless(r: RunRecord) -> dict[str, Any]:
    """A record without its measured wall time (the stand-in's other fields are seeded)."""
    return {k: v for k, v in r.to_json_dict().items() if k != "wall_time_s"}


def _config(**kw: Any) -> SweepConfig:
    base: dict[str, Any] = dict(
        planners=("A", "B"), seeds=(0, 1, 2), time_limit_s=0.5, backend=BACKEND
    )
    base.update(kw)
    return SweepConfig(**base)


# ---------------------------------------------------------------------------------------------
# Records.


def _rec(**kw: Any) -> RunRecord:
    return make_record(**kw)


def test_records_round_trip_and_truncated_tail(tmp_path):
    recs = [_rec(seed=0), _rec(seed=1, status="failed", execution_time_s=math.nan, validated=None)]
    store = RunStore(tmp_path / "runs.jsonl")
    store.append(recs)
    with store.path.open("a") as fh:
        fh.write('{"problem": "p0", "plan')  # a sweep killed mid-write
    back = store.load()
    assert set(back) == {r.key for r in recs}
    assert back[("p0", "A", 1)].validated is None
    assert math.isnan(back[("p0", "A", 1)].execution_time_s)
    assert (
        back[("p0", "A", 0)] == recs[0]
        or back[("p0", "A", 0)].to_json_dict() == recs[0].to_json_dict()
    )
    csv_back = read_csv(write_csv(tmp_path / "r.csv", recs))
    assert [r.to_json_dict() for r in csv_back] == [r.to_json_dict() for r in recs]
    with pytest.raises(ValueError, match="status"):
        _rec(status="great")


# ---------------------------------------------------------------------------------------------
# OMPL log -> ompl_benchmark_statistics -> SQLite (the bar's round trip).


def test_ompl_log_round_trip_through_benchmark_statistics(tmp_path):
    rng = np.random.default_rng(3)
    recs = []
    for prob in ("p0", "p1"):
        for planner in ("TRRT", "RRT", "py-RRTConnect"):
            for seed in range(4):
                solved = seed != 3 or planner != "RRT"
                t = float(rng.uniform(0.001, 0.5))
                recs.append(
                    _rec(
                        problem=prob, planner=planner, seed=seed, planning_time_s=t,
                        status="solved" if solved else "failed",
                        planner_status="Exact solution" if solved else "Timeout",
                        execution_time_s=float(rng.uniform(1, 5)) if solved else math.nan,
                    )
                )  # fmt: skip
    logs = write_ompl_logs(
        tmp_path / "logs", recs, planner_settings={"TRRT": {"time_limit_s": 1.0}},
        problem_info={"p0": {"n_fruit": 30, "dof": 6}},
    )  # fmt: skip
    assert [p.name for p in logs] == ["harvest_p0.log", "harvest_p1.log"]
    db = run_benchmark_statistics(logs, tmp_path / "bench.db")
    con = sqlite3.connect(db)
    exps = dict(con.execute("SELECT name, runcount FROM experiments").fetchall())
    assert exps == {"harvest_p0": 4, "harvest_p1": 4}
    planners = {n for (n,) in con.execute("SELECT name FROM plannerConfigs")}
    assert planners == {"TRRT", "RRT", "py-RRTConnect"}
    rows = con.execute(
        "SELECT e.name, p.name, r.seed, r.time, r.solved, r.status, r.execution_time "
        "FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id "
        "JOIN experiments e ON r.experimentid = e.id"
    ).fetchall()
    assert len(rows) == len(recs)
    by_key = {(f"harvest_{r.problem}", r.planner, r.seed): r for r in recs}
    for exp, planner, seed, t, solved, status, exec_t in rows:
        rec = by_key[(exp, planner, seed)]
        assert t == pytest.approx(rec.planning_time_s, rel=1e-12)
        assert bool(solved) == (rec.status == "solved")
        assert status == (6 if rec.status == "solved" else 4)
        if rec.status == "solved":
            assert exec_t == pytest.approx(rec.execution_time_s)
        else:
            assert exec_t is None
    enum = dict(con.execute("SELECT value, description FROM enums WHERE name='status'"))
    assert enum[6] == "Exact solution" and enum[4] == "Timeout"
    assert {r[0] for r in con.execute("SELECT solution_clearance FROM runs")} == {None}
    (n_fruit,) = con.execute("SELECT n_fruit FROM experiments WHERE name='harvest_p0'").fetchone()
    assert n_fruit == 30
    # the views the script builds for Planner Arena exist and rank every planner
    assert len(con.execute("SELECT * FROM bestPlannerConfigs").fetchall()) == 3


# ---------------------------------------------------------------------------------------------
# Table and plots.


def test_table_cells_are_median_and_p95_of_the_runs():
    rng = np.random.default_rng(5)
    recs = []
    for target in ("target1", "standard"):
        for planner in ("RRT", "TRRT"):
            for seed in range(20):
                pp = float(rng.uniform(0.01, 1))
                ex = float(rng.uniform(2, 9))
                failed = planner == "RRT" and seed < 5
                recs.append(
                    _rec(
                        problem=f"{target}_x", target=target, planner=planner, seed=seed,
                        path_plan_s=pp, status="failed" if failed else "solved",
                        execution_time_s=math.nan if failed else ex,
                        sum_s=math.nan if failed else pp + ex,
                    )
                )  # fmt: skip
    sums = {(s.target, s.planner): s for s in summarise(recs)}
    for (target, planner), s in sums.items():
        mine = [r for r in recs if r.target == target and r.planner == planner]
        ok = [r for r in mine if r.status == "solved"]
        assert s.n_runs == 20 and s.n_solved == len(ok)
        assert s.path_plan_median_s == pytest.approx(np.median([r.path_plan_s for r in mine]))
        assert s.sum_p95_s == pytest.approx(np.percentile([r.sum_s for r in ok], 95))
        assert s.harvest_median_s == pytest.approx(np.median([r.execution_time_s for r in ok]))
    text = format_table(recs, planners=["TRRT", "RRT"])
    lines = text.splitlines()
    assert lines[0].split("|")[3].strip() == "TRRT"
    assert sum("PathPlan [s]" in ln for ln in lines) == 2
    assert sum("Sum [s]" in ln for ln in lines) == 2
    assert sum("clearance [mm]" in ln for ln in lines) == 2
    assert any("15/20" in ln for ln in lines)


def test_box_plots_write_pngs(tmp_path):
    recs = [
        _rec(planner=p, seed=s, path_plan_s=0.01 * (s + 1)) for p in ("A", "B") for s in range(5)
    ]
    paths = box_plots(recs, tmp_path)
    assert [p.name for p in paths] == ["planning_time.png", "execution_time.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


# ---------------------------------------------------------------------------------------------
# Sweeps: process pool, resume, errors, Ray.


def test_sweep_process_pool_writes_everything_and_resumes(tmp_path):
    problems = _problems()
    cfg = _config(planners=("A", "B", "Raising", "Failing"))
    res = run_sweep(problems, cfg, tmp_path, workers=2, progress=False)
    assert res.n_new_runs == 3 * 4 * 3
    keys = {r.key for r in res.records}
    assert keys == {(p.name, pl, s) for p in problems for pl in cfg.planners for s in cfg.seeds}
    by = {r.key: r for r in res.records}
    for p in problems:
        for s in cfg.seeds:
            r = by[(p.name, "A", s)]
            assert r.status == "solved" and r.n_waypoints >= 2
            assert r.sum_s == pytest.approx(r.path_plan_s + r.execution_time_s)
            assert r.path_length_rad >= np.linalg.norm(p.goal - p.start) - 1e-12
            # execution under 1.5 rad/s can't beat the slowest joint's straight travel
            assert r.execution_time_s >= np.max(np.abs(p.goal - p.start)) / 1.5 - 1e-9
            assert by[(p.name, "Raising", s)].status == "error"
            assert "stand-in planner failure" in by[(p.name, "Raising", s)].error
            assert by[(p.name, "Failing", s)].status == "failed"
            assert math.isnan(by[(p.name, "Failing", s)].execution_time_s)
    for role in ("json", "csv", "table", "db"):
        assert Path(res.files[role]).exists()
    assert len(res.files["logs"]) == 3 and len(res.files["plots"]) == 2
    assert len(json.loads(Path(res.files["json"]).read_text())) == len(res.records)
    assert "| target1" in res.table and "| standard" in res.table

    # resume: only the runs that raised are planned again
    again = run_sweep(problems, cfg, tmp_path, workers=0, progress=False, plots=False,
                      write_db=False)  # fmt: skip
    assert again.n_new_runs == 3 * 3
    assert [_timeless(r) for r in again.records if r.planner == "A"] == [
        _timeless(r) for r in res.records if r.planner == "A"
    ]
    # a new seed plans only that seed
    more = run_sweep(problems, _config(planners=cfg.planners, seeds=(0, 1, 2, 3)), tmp_path,
                     workers=0, progress=False, plots=False, write_db=False)  # fmt: skip
    assert more.n_new_runs == 3 * 4 * 1 + 3 * 3
    # other settings in the same folder are refused
    with pytest.raises(ValueError, match="other settings"):
        run_sweep(problems, _config(time_limit_s=2.0), tmp_path, workers=0, progress=False)


def test_execution_time_is_the_executives_timing(tmp_path):
    from harvest_plan.planning.timing import JointLimits, time_parameterize

    problems = _problems(n=3)
    cfg = _config(planners=("A",), seeds=tuple(range(8)))
    spline = run_sweep(problems, cfg, tmp_path / "s", workers=0, progress=False, plots=False,
                       write_db=False)  # fmt: skip
    linear = run_sweep(problems, dataclasses.replace(cfg, timing="linear"), tmp_path / "l",
                       workers=0, progress=False, plots=False, write_db=False)  # fmt: skip
    by_linear = {r.key: r for r in linear.records}
    lim = JointLimits(np.full(3, 1.5), np.full(3, 3.0))
    used = set()
    for r in spline.records:
        prob = next(p for p in problems if p.name == r.problem)
        path = StandInBackend().plan(prob, "A", r.seed, 0.5, {}, "fast").path
        rest_to_rest = time_parameterize(path, lim, "linear").duration_s
        lin = by_linear[r.key]
        assert lin.timing == "linear"
        assert lin.execution_time_s == pytest.approx(rest_to_rest)
        smooth = time_parameterize(path, lim, "spline")
        inside = np.all(np.abs(smooth.dense_samples(0.01)[1]) <= FREE_BOX_RAD)
        if len(path) > 2 and inside and smooth.duration_s < rest_to_rest:
            assert r.timing == "spline"
            assert r.execution_time_s == pytest.approx(smooth.duration_s)
        else:  # one segment, a slower spline or one that leaves the free box: the polyline
            assert r.timing == "linear"
            assert r.execution_time_s == pytest.approx(rest_to_rest)
        used.add(r.timing)
    assert used == {"spline", "linear"}  # the stand-in's paths exercise both branches
    with pytest.raises(ValueError, match="timing"):
        _config(timing="smooth")


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie has exited; only its parent may reap it


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_driver_is_killed(tmp_path):
    """A sweep's driver killed by SIGTERM must not leave its pool planning on."""
    import os
    import signal
    import subprocess
    import time

    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    driver = f"""
import sys
sys.path[:0] = {[str(Path(__file__).parent), str(Path(__file__).parents[2])]!r}
import {__name__} as tb
from harvest_plan.bench.sweep import run_sweep
cfg = tb._config(planners=("Sleeping",), seeds=(0, 1),
                 planner_params={{"Sleeping": {{"pid_dir": {str(pid_dir)!r}, "sleep_s": 120}}}})
run_sweep(tb._problems(2), cfg, {str(tmp_path / "out")!r}, workers=2, progress=False,
          plots=False, write_db=False)
"""
    proc = subprocess.Popen([sys.executable, "-c", driver])
    try:
        deadline = time.monotonic() + 120
        while len(list(pid_dir.glob("*.pid"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the driver ended before its workers started planning"
            time.sleep(0.2)
        workers = [int(f.stem) for f in pid_dir.glob("*.pid")]
        assert len(workers) == 2 and all(_alive(w) for w in workers)
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), "workers outlived their driver"
    finally:
        proc.kill()
        for w in pid_dir.glob("*.pid"):
            if _alive(int(w.stem)):
                os.kill(int(w.stem), signal.SIGKILL)


def test_sweep_survives_a_worker_that_dies(tmp_path):
    problems = _problems(n=1)
    cfg = _config(planners=("A", "Crashing"), seeds=(0, 1))
    res = run_sweep(problems, cfg, tmp_path, workers=1, progress=False, plots=False,
                    write_db=False)  # fmt: skip
    by = {r.key: r for r in res.records}
    assert all(by[("p0", "A", s)].status == "solved" for s in (0, 1))
    crashed = [by[("p0", "Crashing", s)] for s in (0, 1)]
    assert all(r.status == "error" and "died" in r.error for r in crashed)
    assert len(plan_batches(problems, cfg, RunStore(tmp_path / "runs.jsonl").load())) == 1


def test_plan_batches_skip_finished_keys():
    problems = _problems(n=2)
    cfg = _config(peer_planners=("RRTConnect",))
    done = {("p0", "A", 0): _rec(problem="p0", planner="A", seed=0)}
    batches = plan_batches(problems, cfg, done)
    a_p0 = [
        b for b in batches if b.kind == "plan" and b.problem_index == 0 and b.planners == ("A",)
    ]
    assert a_p0[0].seeds == (1, 2)
    peers = [b for b in batches if b.kind == "peer"]
    assert len(peers) == 2 and all(b.seeds == cfg.seeds for b in peers)
    done_err = {("p0", "A", 0): _rec(problem="p0", planner="A", seed=0, status="error")}
    assert plan_batches(problems, cfg, done_err)[0].seeds == (0, 1, 2)


def test_sweep_on_local_ray_matches_process_pool(tmp_path):
    ray = pytest.importorskip("ray")
    problems = _problems(n=1)
    cfg = _config()
    local = run_sweep(problems, cfg, tmp_path / "pool", workers=0, progress=False,
                      plots=False, write_db=False)  # fmt: skip
    remote = run_sweep(problems, cfg, tmp_path / "ray", executor="ray", workers=1,
                       progress=False, plots=False, write_db=False)  # fmt: skip
    assert not ray.is_initialized()
    assert remote.n_new_runs == len(local.records) == 1 * 2 * 3
    assert [_timeless(r) for r in remote.records] == [_timeless(r) for r in local.records]


# ---------------------------------------------------------------------------------------------
# The peer (PyPI ompl + Python Pinocchio/Coal callback), in child interpreters.


def _ur5_problem(name="ur5", blocked=True):
    import coal
    import pinocchio as pin

    from harvest_plan.paths import example_robot_data_share

    share = example_robot_data_share()
    urdf = share / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    xml = urdf.read_text()
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    start = np.array([0.0, -1.2, 1.2, 0.0, 1.0, 0.0])
    goal = np.array([2.0, -1.2, 1.2, 0.0, 1.0, 0.0])
    mid = 0.5 * (start + goal)
    pin.framesForwardKinematics(model, data, mid)
    centre = data.oMf[model.getFrameId("wrist_3_link")].translation.copy()
    T = np.eye(4)
    T[:3, 3] = centre
    obstacles = [{"name": "ball", "kind": 0, "size": [0.12, 0.0, 0.0], "pose": T.tolist()}]
    prob = PeerProblem(
        name=name, urdf_xml=xml, package_dirs=(str(share),),
        joint_names=tuple(model.names[1:]), q_full=tuple(np.zeros(model.nq)),
        lower=tuple([-np.pi] * 6), upper=tuple([np.pi] * 6),
        start=tuple(start), goal=tuple(goal), robot_pairs=(),
        obstacles=tuple(obstacles if blocked else ()),
    )  # fmt: skip

    gm = pin.buildGeomFromUrdfString(
        model, xml, pin.GeometryType.COLLISION, package_dirs=[str(share)]
    )
    gid = gm.addGeometryObject(
        pin.GeometryObject("ball", 0, 0, pin.SE3(np.eye(3), centre), coal.Sphere(0.12))
    )
    for i in range(gid):
        gm.addCollisionPair(pin.CollisionPair(i, gid))
    gdata = pin.GeometryData(gm)

    def collides(q):
        return bool(pin.computeCollisions(model, data, gm, gdata, np.asarray(q, float), True))

    return prob, collides


def test_peer_plans_around_an_obstacle_deterministically():
    prob, collides = _ur5_problem()
    start, goal = np.array(prob.start), np.array(prob.goal)
    assert not collides(start) and not collides(goal)
    assert any(collides(start + t * (goal - start)) for t in np.linspace(0, 1, 101))
    bad_start = PeerProblem.from_dict({**prob.to_dict(), "name": "bad", "start": list(
        0.5 * (start + goal))})  # fmt: skip
    # unsimplified: the simplifier's time budget makes simplified paths timing-dependent
    runs = run_peer([prob, bad_start], planners=("RRTConnect",), seeds=(0, 1), time_limit_s=5.0,
                    simplify=False)  # fmt: skip
    ok = [r for r in runs if r.problem == "ur5"]
    assert [r.status for r in ok] == ["solved", "solved"]
    for r in ok:
        assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)
        assert r.validated is True and r.n_checks > 0
        for a, b in zip(r.path[:-1], r.path[1:], strict=True):
            n = int(np.ceil(np.max(np.abs(b - a)) / 0.005)) + 1
            assert not any(collides(a + t * (b - a)) for t in np.linspace(0, 1, n))
    bad = [r for r in runs if r.problem == "bad"]
    assert [r.status for r in bad] == ["failed", "failed"]
    assert bad[0].planner_status == "Invalid start"
    again = run_peer([prob], planners=("RRTConnect",), seeds=(0, 1), time_limit_s=5.0,
                     simplify=False)  # fmt: skip
    assert all(np.array_equal(a.path, b.path) for a, b in zip(ok, again, strict=True))


# ---------------------------------------------------------------------------------------------
# The real backend (compiled core) end to end, with the peer beside it.


def test_harvest_backend_sweep_with_peer(tmp_path):
    from harvest_plan.planning.planner import Planner
    from harvest_plan.robot.dual_arm import DualArmRobot
    from harvest_plan.scene.scene import Scene, Sphere

    robot = DualArmRobot.default()
    scene = Scene((Sphere.at("fruit_0", [0.3, 0.6, 1.4], 0.05),))
    ctx = Planner(robot, scene)
    grp = robot.groups["upper"]
    rng = np.random.default_rng(11)
    lo, hi = np.maximum(grp.lower, -3.0), np.minimum(grp.upper, 3.0)
    while True:  # a start and a goal 0.6 rad away on the straight line, so every planner solves it
        q = ctx.q_fixed.copy()
        q[grp.q_indices] = rng.uniform(lo, hi)
        start = q[grp.q_indices]
        goal = np.clip(start + rng.choice([-0.6, 0.6], grp.dof), lo, hi)
        if ctx.is_free(q) and ctx.validate_path("upper", np.stack([start, goal]))[0]:
            break
    free = [start, goal]
    prob = BenchProblem("upper_free", "target1", "upper", scene, free[0], free[1])
    cfg = SweepConfig(planners=("TRRT", "RRTConnect"), peer_planners=("RRTConnect",),
                      seeds=(0, 1), time_limit_s=2.0)  # fmt: skip
    res = run_sweep([prob], cfg, tmp_path, workers=0, progress=False, plots=False)
    assert len(res.records) == 6
    for r in res.records:
        assert r.status == "solved" and r.validated, r
        assert r.path_length_rad >= np.linalg.norm(free[1] - free[0]) - 1e-9
        assert r.execution_time_s > 0 and r.sum_s > r.execution_time_s
    trrt = [r for r in res.records if r.planner == "TRRT"]
    assert all(math.isfinite(r.cost) and r.n_checks > 0 for r in trrt)
    # clearance is measured the same way for the core's and the peer's paths
    assert all(0.0 <= r.min_clearance_m <= 1.0 for r in res.records)
    con = sqlite3.connect(res.files["db"])
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 6


def test_a_sweep_exits_without_leaking_compiled_objects(tmp_path):
    """The worker cache keeps the compiled collision world between runs; it must be dropped
    before the interpreter unloads the extension, or nanobind reports it leaked at exit."""
    import subprocess

    out = subprocess.run(
        [sys.executable, "-m", "harvest_plan.bench.runner", "--problems", "reference", "--runs",
        "1",
         "--planners", "RRT", "--out", str(tmp_path), "--quiet", "--no-db", "--no-plots"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "leaked" not in out.stderr, out.stderr


def test_cli_help_and_bad_arguments(capsys):
    from harvest_plan.bench.runner import main as bench_main

    with pytest.raises(SystemExit) as exc:
        bench_main(["--help"])
    assert exc.value.code == 0
    assert "--peer-planners" in capsys.readouterr().out
    assert bench_main(["--runs", "0"]) == 2  # one error line, no traceback (issue 19)
    assert "harvest-plan bench: error: --runs must be >= 1" in capsys.readouterr().err
    with pytest.raises(ValueError, match="repeat"):
        SweepConfig(seeds=(1, 1), backend=BACKEND)
