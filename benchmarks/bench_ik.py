"""Closed-form UR IK: accuracy against Pinocchio FK, and speed against Pinocchio CLIK.

Usage::

    .venv/bin/python -m benchmarks.bench_ik [--samples 10000] [--batch 100000] [--seed 0]

Accuracy: random joint vectors q (uniform in [-π, π]) → Pinocchio FK of example-robot-data's
URDF → IK → Pinocchio FK of every returned solution; max position / rotation error, and the
share of samples whose original q is among the solutions. *Singular* samples (excluded from
the recovery rate, not from the error bars) are |sin θ5| < 1e-3 (wrist: θ6 is free), |sin θ3| <
1e-3 (elbow stretched: branches merge) or a wrist centre within 1 mm of the shoulder
boundary (ρ - d4 < 1e-3 m: the two shoulder branches merge).
Speed, measured side by side in one run: batch IK (all 8 solutions) of ``--batch`` poses,
the single-pose public API, and Pinocchio's iterative CLIK (damped least squares with
``computeFrameJacobian``, one solution per call) on the same poses.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import pinocchio as pin

from harvest_plan.bench.output import write_json
from harvest_plan.robot.ik import UR_DH, ur_ik
from harvest_plan.robot.robot import Robot
from harvest_plan.robot.urdf_builder import ur_urdf_path


def _pin_fk(robot: Robot, q: np.ndarray) -> np.ndarray:
    return np.linalg.inv(robot.frame_pose("base", q)) @ robot.frame_pose("tool0", q)


def _singular(model: str, q: np.ndarray, T: np.ndarray) -> bool:
    p = UR_DH[model]
    p05 = T[:3, 3] - p.d6 * T[:3, 2]
    return bool(
        abs(np.sin(q[4])) < 1e-3 or abs(np.sin(q[2])) < 1e-3 or np.hypot(*p05[:2]) - p.d4 < 1e-3
    )


def clik(
    robot: Robot,
    T_goal: np.ndarray,
    q0: np.ndarray,
    tol: float = 1e-10,
    max_iter: int = 1000,
    damping: float = 1e-6,
) -> tuple[np.ndarray, bool]:
    """Pinocchio's classic CLIK (the documented inverse-kinematics example), tool0 in base."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId("tool0")
    oMdes = pin.SE3(robot.frame_pose("base", q0) @ T_goal)
    q = q0.copy()
    for _ in range(max_iter):
        pin.framesForwardKinematics(model, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if np.linalg.norm(err) < tol:
            return q, True
        J = pin.computeFrameJacobian(model, data, q, fid)
        J = -np.dot(pin.Jlog6(iMd.inverse()), J)
        v = -J.T.dot(np.linalg.solve(J.dot(J.T) + damping * np.eye(6), err))
        q = pin.integrate(model, q, v)
    return q, False


def run(model: str, n_samples: int, n_batch: int, n_clik: int, seed: int) -> dict:
    robot = Robot.from_urdf(ur_urdf_path(model))
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-np.pi, np.pi, (n_samples, 6))
    T = np.stack([_pin_fk(robot, q) for q in Q])
    sols = ur_ik(model, T)
    max_pos = max_rot = 0.0
    recovered = nonsingular = 0
    for q, t, s in zip(Q, T, sols, strict=True):
        valid = s[~np.isnan(s).any(axis=1)]
        for sol in valid:
            Ts = _pin_fk(robot, sol)
            max_pos = max(max_pos, float(np.linalg.norm(Ts[:3, 3] - t[:3, 3])))
            max_rot = max(max_rot, float(np.linalg.norm(pin.log3(Ts[:3, :3].T @ t[:3, :3]))))
        if not _singular(model, q, t):
            nonsingular += 1
            d = np.abs(np.angle(np.exp(1j * (valid - q)))).max(axis=1)
            recovered += bool(valid.size and d.min() < 1e-6)
    # Speed: batch of n_batch poses (tiled from the accuracy set), best of 3.
    Tb = T[np.arange(n_batch) % n_samples]
    batch_s = min(_timed(lambda: ur_ik(model, Tb)) for _ in range(3))
    single = [_timed(lambda t=t: ur_ik(model, t)) for t in T[:2000]]
    clik_times, clik_ok = [], 0
    for t in T[:n_clik]:
        t0 = time.perf_counter()
        _, ok = clik(robot, t, np.zeros(6))
        clik_times.append(time.perf_counter() - t0)
        clik_ok += ok
    single_med = float(np.median(single))
    clik_med = float(np.median(clik_times))
    return {
        "model": model,
        "seed": seed,
        "samples": n_samples,
        "max_position_error_m": max_pos,
        "max_rotation_error_rad": max_rot,
        "nonsingular_samples": nonsingular,
        "recovered_rate_nonsingular": recovered / max(nonsingular, 1),
        "batch_poses": n_batch,
        "batch_poses_per_s": n_batch / batch_s,
        "single_pose_median_us": single_med * 1e6,
        "clik_poses": n_clik,
        "clik_converged": clik_ok,
        "clik_median_us": clik_med * 1e6,
        "speedup_single_vs_clik": clik_med / single_med,
        "speedup_batch_per_pose_vs_clik": clik_med / (batch_s / n_batch),
    }


def _timed(fn: object) -> float:
    t0 = time.perf_counter()
    fn()  # type: ignore[operator]
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description="UR IK accuracy and speed benchmark")
    parser.add_argument("--samples", type=int, default=10000)
    parser.add_argument("--batch", type=int, default=100000)
    parser.add_argument("--clik", type=int, default=200, help="poses solved by CLIK")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the records to this file")
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()} {platform.processor() or ''} python "
        f"{platform.python_version()} pinocchio {pin.__version__}"
    )
    records = [run(m, args.samples, args.batch, args.clik, args.seed) for m in ("ur3", "ur5")]
    for r in records:
        print(
            f"{r['model']}: seed {r['seed']}  max |Δp| {r['max_position_error_m']:.2e} m  "
            f"max |Δθ| {r['max_rotation_error_rad']:.2e} rad  recovered "
            f"{100 * r['recovered_rate_nonsingular']:.3f}% of {r['nonsingular_samples']} "
            f"non-singular samples\n"
            f"     batch {r['batch_poses_per_s']:,.0f} poses/s (all solutions)  single "
            f"{r['single_pose_median_us']:.1f} µs median  CLIK {r['clik_median_us']:.0f} µs "
            f"median ({r['clik_converged']}/{r['clik_poses']} converged)  ratio CLIK/single "
            f"{r['speedup_single_vs_clik']:.0f}×  CLIK/batch-per-pose "
            f"{r['speedup_batch_per_pose_vs_clik']:.0f}×"
        )
    write_json(args.json, records, indent=2)


if __name__ == "__main__":
    main()
