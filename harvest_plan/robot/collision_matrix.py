"""Disabled-collision matrix by sampling, like MoveIt's setup assistant, and SRDF output.

A link pair is disabled when it is

* ``Adjacent``: parent and child links of one joint (fixed joints are walked through to the
  nearest link with collision geometry);
* ``Always``: in collision in every sampled configuration (e.g. overlapping meshes at a
  joint) — checking it would make every state invalid;
* ``Never``: never in collision in ``n_samples`` uniform configurations **and** never
  closer than ``never_margin_m`` — the distance margin keeps rare contacts enabled, where
  a plain "no hit seen" rule would drop them.

Everything else stays checked: self-collision, arm-arm and arm-body contacts.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from harvest_plan._io import write_text_atomic
from harvest_plan._validation import as_float, as_int
from harvest_plan.robot.adjacency import adjacent_link_pairs_of
from harvest_plan.robot.robot import Robot, disable_cached_gjk_guess

__all__ = ["DisabledPair", "adjacent_link_pairs", "compute_disabled_pairs", "write_srdf"]


@dataclass(frozen=True)
class DisabledPair:
    """One disabled link pair with the reason (``Adjacent``, ``Always`` or ``Never``)."""

    link1: str
    link2: str
    reason: str


def _links_with_geometry(robot: Robot) -> set[str]:
    return {robot.link_of_geometry(i) for i in range(len(robot.collision_model.geometryObjects))}


def adjacent_link_pairs(robot: Robot) -> set[tuple[str, str]]:
    """Parent/child link pairs of every joint, walking fixed joints up to a link with geometry.

    The pairs :class:`~harvest_plan.robot.robot.Robot` disables by default without an SRDF.
    """
    return adjacent_link_pairs_of(robot.urdf_xml, _links_with_geometry(robot))


def compute_disabled_pairs(
    robot: Robot,
    n_samples: int = 10000,
    never_margin_m: float = 0.02,
    n_distance_samples: int = 2000,
    seed: int = 0,
) -> list[DisabledPair]:
    """Sample configurations and classify link pairs (see the module docstring).

    Args:
        robot: The robot; its current ``disabled_link_pairs`` are ignored.
        n_samples: Uniform random configurations within the joint limits.
        never_margin_m: A never-colliding pair is disabled only if its minimum distance
            over the distance samples stays above this, m.
        n_distance_samples: How many of the samples also compute distances.
        seed: RNG seed.

    Returns:
        Disabled pairs sorted by (link1, link2).

    Raises:
        InvalidInputError: ``n_samples`` < 1, ``n_distance_samples`` < 0 (at most
            ``n_samples`` are used),
            ``never_margin_m`` not finite and >= 0, or ``seed`` not an integer >= 0.
    """
    n_samples = as_int("n_samples", n_samples, low=1)
    n_distance_samples = as_int("n_distance_samples", n_distance_samples, low=0)
    never_margin_m = as_float("never_margin_m", never_margin_m, low=0.0)
    seed = as_int("seed", seed, low=0)
    model, gm = robot.model, robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    n_geom = len(gm.geometryObjects)
    link = [robot.link_of_geometry(i) for i in range(n_geom)]
    adjacent = adjacent_link_pairs(robot)
    pair_links: list[tuple[str, str]] = []
    for i in range(n_geom):
        for j in range(i + 1, n_geom):
            if gm.geometryObjects[i].parentJoint == gm.geometryObjects[j].parentJoint:
                continue
            lp = (min(link[i], link[j]), max(link[i], link[j]))
            if lp in adjacent:
                continue
            gm.addCollisionPair(pin.CollisionPair(i, j))
            pair_links.append(lp)
    data, gdata = model.createData(), pin.GeometryData(gm)
    disable_cached_gjk_guess(gdata)
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    hits = np.zeros(len(pair_links), dtype=np.int64)
    min_dist = np.full(len(pair_links), np.inf)
    for k in range(n_samples):
        q = rng.uniform(lo, hi)
        pin.computeCollisions(model, data, gm, gdata, q, False)
        hits += [r.isCollision() for r in gdata.collisionResults]
        if k < n_distance_samples:
            pin.computeDistances(model, data, gm, gdata, q)
            min_dist = np.minimum(min_dist, [r.min_distance for r in gdata.distanceResults])
    per_link: dict[tuple[str, str], list[int]] = {}
    for idx, lp in enumerate(pair_links):
        per_link.setdefault(lp, []).append(idx)
    out = [DisabledPair(a, b, "Adjacent") for a, b in sorted(adjacent)]
    for lp, idxs in sorted(per_link.items()):
        h = hits[idxs].max()
        if h == n_samples:
            out.append(DisabledPair(lp[0], lp[1], "Always"))
        elif hits[idxs].sum() == 0 and min_dist[idxs].min() > never_margin_m:
            out.append(DisabledPair(lp[0], lp[1], "Never"))
    return sorted(out, key=lambda p: (p.link1, p.link2))


def write_srdf(
    path: str | Path, robot_name: str, pairs: list[DisabledPair], comment: str = ""
) -> None:
    """Write an SRDF holding the disabled pairs (MoveIt's ``disable_collisions`` format)."""
    root = ET.Element("robot", name=robot_name)
    if comment:
        root.append(ET.Comment(f" {comment} "))
    for p in pairs:
        ET.SubElement(root, "disable_collisions", link1=p.link1, link2=p.link2, reason=p.reason)
    ET.indent(root, space="  ")
    write_text_atomic(
        path, '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    )
