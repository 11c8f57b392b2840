"""Ground-truth audit: the whole run replayed in time against the real scene.

Both arms' timelines are sampled (full ``(nq,)`` configurations, at most
``validation_step_rad`` of joint motion and ``max_sweep_m`` of motion of any point of an arm
apart, ``twist_audit_step_rad`` during twists) and
checked with the exact meshes against every fruit not yet picked; the target fruit may touch
its arm's end-effector from insertion start to twist end and is gone afterwards. Times in s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from harvest_plan.executive.arm_configuration import configurations_at
from harvest_plan.executive.params import ExecutiveParams
from harvest_plan.executive.report import Contact
from harvest_plan.executive.scene_switch import SceneSwitch
from harvest_plan.executive.timeline import ArmTimeline
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.sweep import joint_sweep_radii
from harvest_plan.scene.scene import Scene

__all__ = ["audit_run", "contact_kind"]


def _scene_events(
    timelines: Mapping[str, ArmTimeline], gt: Mapping[str, str]
) -> list[tuple[float, str, str, str]]:
    """Sorted ``(time s, "allow" | "remove", fruit, end-effector link)`` scene changes."""
    events: list[tuple[float, str, str, str]] = []
    for arm, tl in timelines.items():
        for seg in tl.segments:
            name = gt.get(seg.target) if seg.target is not None else None
            if name is None:
                continue
            if seg.kind == "insertion":
                events.append((seg.t0_s, "allow", name, f"{arm}_ee"))
            if seg.kind == "twist":
                events.append((seg.t1_s, "remove", name, f"{arm}_ee"))
    events.sort()
    return events


def audit_run(
    robot: DualArmRobot,
    truth: Scene,
    timelines: Mapping[str, ArmTimeline],
    gt: Mapping[str, str],
    params: ExecutiveParams,
    switch: SceneSwitch,
) -> tuple[list[Contact], int]:
    """Replay both arms against the ground-truth scene.

    Args:
        robot: The dual-arm robot.
        truth: The ground-truth scene, ``world``.
        timelines: Per-arm timelines of the run.
        gt: Target name → ground-truth fruit name (targets without one never leave the scene).
        params: Executive parameters (sampling steps).
        switch: The shared backend (switched to the ground-truth variants).

    Returns:
        ``(contacts, number of sampled configurations)``: one contact per run of consecutive
        colliding samples and colliding pair.
    """
    p = params
    end = max(tl.end_s for tl in timelines.values())
    t = np.union1d(
        *(
            tl.sample_times(
                0.0,
                end,
                p.validation_step_rad,
                p.twist_audit_step_rad,
                joint_sweep_radii(robot, robot.groups[arm]),
                p.max_sweep_m,
            )
            for arm, tl in timelines.items()
        )
    )
    q = configurations_at(robot, timelines, t)
    events = _scene_events(timelines, gt)
    bounds = [0.0] + [e[0] for e in events] + [math.inf]
    allowed: set[tuple[str, str]] = set()
    removed: set[str] = set()
    contacts: list[Contact] = []
    prev_bad = False
    for i in range(len(bounds) - 1):
        if i > 0:
            _, kind, name, link = events[i - 1]
            if kind == "allow":
                allowed.add((name, link))
            else:
                removed.add(name)
                allowed.discard((name, link))
        mask = (t >= bounds[i]) & (t < bounds[i + 1])
        if not np.any(mask):
            continue
        switch.use(truth, frozenset(removed), tuple(sorted(allowed)))
        free = switch.backend.is_free(q[mask])
        # One contact record per run of consecutive colliding samples.
        before = np.concatenate([[not prev_bad], free[:-1]])
        for k in np.nonzero(~free & before)[0]:
            qk = q[mask][k]
            for pair in switch.backend.contacts(qk):
                contacts.append(Contact(float(t[mask][k]), contact_kind(pair), pair))
        prev_bad = bool(not free[-1])
    return contacts, int(t.size)


def contact_kind(pair: tuple[str, str]) -> str:
    """Kind of a contact between two named things (scene objects or robot links).

    ``"arm-fruit"``, ``"arm-trellis"``, ``"arm-arm"``, ``"arm-body"`` or ``"self"``.
    """
    a, b = pair
    names = (a, b)
    if any(n.startswith(("fruit", "target")) for n in names):
        return "arm-fruit"
    if any(n.startswith(("branch", "post", "wire")) for n in names):
        return "arm-trellis"
    arms = {n.split("_", 1)[0] for n in names}
    if arms == {"upper", "lower"}:
        return "arm-arm"
    if any(n.startswith(("body", "cam")) for n in names):
        return "arm-body"
    return "self"
