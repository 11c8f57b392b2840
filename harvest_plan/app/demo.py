"""The simulated harvest of a row (``harvest-plan demo``) or of one stop (``--single-stop``).

Row (:func:`run_row_demo`): row (seeded, :mod:`harvest_plan.scene.row`) → at each stop the four
synthetic cameras + :mod:`perception` → :class:`~harvest_plan.executive.row_executive.RowHarvester`
(fruit map, stop planning, one executive run per stop) → JSON report + meshcat HTML preview.

One stop (:func:`run_demo`): orchard (seeded) → targets (synthetic cameras + :mod:`perception`,
or ground truth) → :class:`~harvest_plan.executive.executive.HarvestExecutive` → JSON report +
meshcat HTML preview.

This module (with :mod:`harvest_plan.executive.executive` and :mod:`harvest_plan.app.cli`) is where
``harvest_plan`` and ``perception`` meet; ``perception`` is imported only in perception mode.
"""

from __future__ import annotations

import importlib.util
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from harvest_plan._validation import as_choice
from harvest_plan.exceptions import InvalidInputError
from harvest_plan.executive.executive import (
    ExecutiveParams,
    HarvestExecutive,
    HarvestRun,
    PlannerBackend,
    Target,
)
from harvest_plan.executive.fruit_map import Observation
from harvest_plan.executive.row_executive import RowHarvester
from harvest_plan.executive.row_params import RowHarvestParams, StopObservation
from harvest_plan.executive.row_report import RowReport
from harvest_plan.executive.row_run import RowRun
from harvest_plan.robot.dual_arm import DualArmRobot
from harvest_plan.robot.urdf_builder import DEFAULT_CAMERA_FRAMES
from harvest_plan.scene.orchard import Orchard, generate_orchard
from harvest_plan.scene.row import Row, generate_row
from harvest_plan.scene.scene import Scene, Sphere

logger = logging.getLogger(__name__)

TARGET_SOURCES = ("perception", "ground-truth")
"""Where a demo's targets come from: the simulated cameras, or the generator's fruit."""

__all__ = [
    "DEFAULT_STOP_X_RANGE_M",
    "check_targets",
    "DemoConfig",
    "DemoResult",
    "RowDemoConfig",
    "RowDemoResult",
    "perceive_observations",
    "preview_run_kwargs",
    "row_perceiver",
    "run_row_demo",
    "write_row_preview",
    "perception_available",
    "run_demo",
    "targets_from_ground_truth",
    "perceive_stop",
    "targets_from_perception",
    "write_run_preview",
]

DEFAULT_STOP_X_RANGE_M = (-0.8, 0.8)
"""Extent along the alley of the default stop, m (60 fruits fit; the arms reach about ±0.5 m)."""


@dataclass(frozen=True)
class DemoConfig:
    """What to simulate.

    Attributes:
        seed: Orchard seed (also the executive's base seed).
        n_fruits: Fruits in the stop (30–120).
        kind: ``"pear"``, ``"apple"`` or ``"mixed"``.
        x_range_m: Stop extent along the alley, m.
        targets: ``"perception"`` (synthetic cameras + the perception package, which must be
            importable) or ``"ground-truth"``.
        executive: Executive parameters.
        max_targets: Harvest only the first this many targets, in harvest order, that some arm
            can grasp collision-free in the planning scene (``None``: every target).
        fruit_padding_m: In perception mode, perceived fruit are planning obstacles with
            their radius grown by this much, m. The default is none: the localiser's error on
            the demo's own views is small (centre median 0.46 mm, p95 2.4 mm: ``python -m
            benchmarks.bench_perception --scene orchard``), and every millimetre of padding
            makes the free-cup test fail on more graspable fruit next to a perceived
            neighbour. Seeds 0-9 with ``--planning-time 0.5``, padding 0 / 1 / 2 / 3 mm: 117
            / 112 / 108 / 103 of 132 graspable fruit picked, 11 / 11 / 10 / 11 contacts, of
            which 0 / 0 / 1 / 1 with a perceived fruit (the rest are fruit the cameras
            missed, and one arm-branch graze with 0 and 1 mm).
        uncertain_score_threshold: In perception mode, fruit found only by detections
            scoring at least this (below the detector's own threshold) are planning obstacles
            (padded like the targets) but not targets: a fruit the detector is unsure of is
            avoided, not picked (``None``: ignored like any other undetected fruit). Seeds
            0-9 with ``--planning-time 0.5`` and no padding: 117 of 132 graspable fruit
            picked either way; contacts 24 without it, 11 with 0.1.
        preview_fps: Samples per simulated second of the HTML animation.
        preview_speed: Simulated seconds per second of playback.
    """

    seed: int = 0
    n_fruits: int = 60
    kind: str = "pear"
    x_range_m: tuple[float, float] = DEFAULT_STOP_X_RANGE_M
    targets: str = "perception"
    executive: ExecutiveParams = field(default_factory=ExecutiveParams)
    max_targets: int | None = None
    fruit_padding_m: float = 0.0
    uncertain_score_threshold: float | None = 0.1
    preview_fps: float = 5.0
    preview_speed: float = 4.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.fruit_padding_m < float("inf")):
            raise InvalidInputError(
                f"fruit_padding_m must be a finite distance >= 0 m, got {self.fruit_padding_m}"
            )


@dataclass
class DemoResult:
    """Outputs of :func:`run_demo`.

    Attributes:
        run: The simulated run (report, timelines).
        orchard: The orchard stop.
        targets_source: Where the targets came from (``"perception"`` or ``"ground-truth"``).
        report_path: Written JSON report (``None`` if not written).
        preview_path: Written HTML preview (``None`` if not written).
    """

    run: HarvestRun
    orchard: Orchard
    targets_source: str
    report_path: Path | None = None
    preview_path: Path | None = None


def perception_available() -> bool:
    """Whether the ``perception`` package (and its torch/OpenCV dependencies) imports."""
    if importlib.util.find_spec("perception") is None:
        return False
    try:
        import perception  # noqa: F401
    except ImportError:
        return False
    return True


def check_targets(targets: str) -> str:
    """``targets``, checked: perception needs its package (no silent fall back to the truth).

    Raises:
        InvalidInputError: ``"perception"`` without an importable perception package.
    """
    if targets == "perception" and not perception_available():
        raise InvalidInputError(
            "--targets perception needs the perception package and its torch/OpenCV "
            "dependencies, which do not import here: install 'harvest_plan[perception]', or "
            "run with --targets ground-truth"
        )
    return targets


def targets_from_ground_truth(orchard: Orchard) -> list[Target]:
    """Every fruit of the orchard, ordered by x (approach side first), lower first in ties.

    Returns:
        Targets named like the scene's fruits (``fruit_<i>``).
    """
    c = orchard.fruit_centre
    order = np.lexsort((c[:, 2], np.round(c[:, 0] / 0.05)))
    return [Target(f"fruit_{i}", c[i], float(orchard.fruit_radius[i])) for i in order]


def targets_from_perception(orchard: Orchard, robot: DualArmRobot, seed: int = 0) -> list[Target]:
    """Render the four robot cameras, detect, localise, merge and order the fruit.

    Uses the trained SSD detector when its weights load, else the colour detector.

    Returns:
        Targets ``target_<k>`` in harvest order (``world`` frame: the perception "arm frame"
        here is the robot's ``world``).
    """
    return perceive_stop(orchard, robot, seed)[0]


def perceive_stop(
    orchard: Orchard,
    robot: DualArmRobot,
    seed: int = 0,
    uncertain_score_threshold: float | None = None,
) -> tuple[list[Target], list[Target]]:
    """The stop's perceived fruit: targets, and fruit only low-scoring detections found.

    Like :func:`targets_from_perception`; with ``uncertain_score_threshold`` below the SSD
    detector's own threshold, the frames are also merged at that threshold, and each fruit
    of that list farther than the merge distance from every target is returned as an
    ``uncertain_<k>`` fruit (world frame): something to avoid, not to pick. The colour
    detector has no such scores (second list empty).

    Returns:
        (targets in harvest order, uncertain fruit).
    """
    fruits, unsure = perceive_observations(orchard, robot, seed, uncertain_score_threshold)
    targets = [Target(f"target_{k}", f.centre_m, float(f.radius_m)) for k, f in enumerate(fruits)]
    uncertain = [
        Target(f"uncertain_{k}", f.centre_m, float(f.radius_m)) for k, f in enumerate(unsure)
    ]
    return targets, uncertain


def _canopy(orchard: Orchard, drop_fruit: np.ndarray | None = None) -> dict[str, Any]:
    """The renderer's canopy dict of an orchard (fruit where ``drop_fruit`` is True left out)."""
    keep = np.ones(orchard.n_fruits, dtype=bool) if drop_fruit is None else ~drop_fruit
    return {
        "fruit_centres": orchard.fruit_centre[keep],
        "fruit_radii": orchard.fruit_radius[keep],
        "fruit_branch": orchard.fruit_branch[keep],
        "fruit_kind": tuple(orchard.fruit_kind[keep]),
        "branch_p0": orchard.branch_p0,
        "branch_p1": orchard.branch_p1,
        "branch_radii": orchard.branch_radius,
        "leaf_centres": orchard.leaf_centre,
        "leaf_normals": orchard.leaf_normal,
        "leaf_radii": orchard.leaf_radius,
        "structure_p0": np.vstack([orchard.post_p0, orchard.wire_p0]),
        "structure_p1": np.vstack([orchard.post_p1, orchard.wire_p1]),
        "structure_radii": np.concatenate([orchard.post_radius, orchard.wire_radius]),
    }


def perceive_observations(
    orchard: Orchard,
    robot: DualArmRobot,
    seed: int = 0,
    uncertain_score_threshold: float | None = None,
    drop_fruit: np.ndarray | None = None,
    points_out: list[np.ndarray] | None = None,
    point_stride: int = 2,
    fruit_coloured_points: bool = False,
) -> tuple[list[Any], list[Any]]:
    """Render the four cameras, detect, localise and merge: perception's own observations.

    Args:
        orchard: The stop (robot ``world``).
        robot: The robot (camera frames at its neutral configuration).
        seed: Render noise seed.
        uncertain_score_threshold: As :func:`perceive_stop`.
        drop_fruit: (n_fruits,) fruit not rendered (already picked), or ``None``.
        points_out: If given, each camera's depth pixels (every ``point_stride``-th row and
            column, valid depth only) are appended as (n, 3) points in ``world``.
        point_stride: Pixel subsampling of ``points_out``.
        fruit_coloured_points: Pass on only the pixels that the colour segmentation
            (``perception.ColorDetector.mask``) marks as fruit.

    Returns:
        ``(targets in harvest order, uncertain)`` as ``perception.FruitObservation`` (centre,
        radius, score), world frame.
    """
    from perception import (
        SAME_FRUIT_DISTANCE_M,
        Camera,
        ColorDetector,
        SSDDetector,
        WeightsNotFoundError,
        order_for_harvest,
        perceive,
    )
    from perception.synthetic import render_rgbd

    canopy = _canopy(orchard, drop_fruit)
    q0 = robot.neutral()
    frames = []
    for k, name in enumerate(DEFAULT_CAMERA_FRAMES):  # the demo's synthetic RGB-D views
        cam = Camera(T_arm_cam=robot.frame_pose(name, q0), name=name)
        frame = render_rgbd(canopy, cam, seed=seed * 10 + k)
        frames.append((frame.rgb, frame.depth_m, cam))
        if points_out is not None:
            z = np.asarray(frame.depth_m, dtype=float)[::point_stride, ::point_stride]
            keep = np.isfinite(z) & (z > 0)
            if fruit_coloured_points:
                keep &= ColorDetector().mask(frame.rgb)[::point_stride, ::point_stride] > 0
            v, u = np.nonzero(keep)
            pts = cam.intrinsics.back_project(u * point_stride, v * point_stride, z[v, u])
            points_out.append(cam.cam_to_arm(pts))
    detector: SSDDetector | ColorDetector
    try:
        detector = SSDDetector(num_threads=1)
    except (WeightsNotFoundError, OSError) as e:
        logger.warning("SSD weights not loadable (%s); using the colour detector", e)
        detector = ColorDetector()
    fruits = order_for_harvest(perceive(frames, detector))
    uncertain: list[Any] = []
    if (
        uncertain_score_threshold is not None
        and isinstance(detector, SSDDetector)
        and uncertain_score_threshold < detector.score_threshold
    ):
        detector.score_threshold = float(uncertain_score_threshold)
        centres = np.array([f.centre_m for f in fruits]).reshape(-1, 3)
        for f in perceive(frames, detector):
            if centres.size and np.linalg.norm(centres - f.centre_m, axis=1).min() <= (
                SAME_FRUIT_DISTANCE_M
            ):
                continue
            uncertain.append(f)
    return list(fruits), uncertain


def _match(targets: list[Target], orchard: Orchard, max_m: float = 0.05) -> dict[str, str]:
    out: dict[str, str] = {}
    used: set[int] = set()
    for t in targets:
        d = np.linalg.norm(orchard.fruit_centre - t.centre_world, axis=1)
        for i in np.argsort(d):
            if d[i] > max_m:
                break
            if int(i) not in used:
                used.add(int(i))
                out[t.name] = f"fruit_{int(i)}"
                break
    return out


def run_demo(
    config: DemoConfig | None = None,
    *,
    out_dir: str | Path | None = "out",
    robot: DualArmRobot | None = None,
    progress: Callable[[int, int], None] | None = None,
    write_preview: bool = True,
) -> DemoResult:
    """Run the whole simulated harvest and write its report and preview.

    Args:
        config: What to simulate.
        out_dir: Folder for ``report.json`` and ``preview.html`` (``None``: write nothing).
        robot: The robot (default :meth:`DualArmRobot.default`).
        progress: ``progress(done, total)`` after each target.
        write_preview: Also write the HTML preview.

    Returns:
        The run, the orchard and the paths written.

    Raises:
        InvalidInputError: On an unknown targets mode, or perception without its package.
    """
    cfg = config or DemoConfig()
    as_choice("targets", cfg.targets, TARGET_SOURCES)
    source = check_targets(cfg.targets)
    robot = robot or DualArmRobot.default()
    orchard = generate_orchard(
        seed=cfg.seed,
        n_fruits=cfg.n_fruits,
        kind=cfg.kind,
        x_range_m=cfg.x_range_m,
    )
    truth = orchard.to_scene()
    if source == "perception":
        targets, uncertain = perceive_stop(orchard, robot, cfg.seed, cfg.uncertain_score_threshold)
        trellis = orchard.to_scene(include=("posts", "wires", "branches"))
        pad = cfg.fruit_padding_m
        scene = trellis.with_objects(
            Sphere.at(t.name, t.centre_world, t.radius_m + pad) for t in targets + uncertain
        )
        gt = _match(targets, orchard)
    else:
        targets = targets_from_ground_truth(orchard)
        scene = truth
        gt = {t.name: t.name for t in targets}
    params = replace(cfg.executive, seed=cfg.seed)
    backend = PlannerBackend(robot)
    executive = HarvestExecutive(robot, scene, backend, params, ground_truth_scene=truth)
    if cfg.max_targets is not None:
        # the first targets in harvest order that some arm can grasp collision-free in the
        # planning scene (the first along x are often beyond both arms)
        targets = [
            t for t in targets if executive.reachable_by(t.centre_world, t.radius_m, t.name, scene)
        ][: cfg.max_targets]
    run = executive.run(
        targets, ground_truth_of=gt, targets_source=source, orchard_seed=cfg.seed, progress=progress
    )
    result = DemoResult(run, orchard, source)
    if out_dir is not None:
        out = Path(out_dir)
        result.report_path = run.report.to_json(out / "report.json")
        if write_preview:
            result.preview_path = write_run_preview(
                out / "preview.html", run, truth, cfg.preview_fps, cfg.preview_speed, orchard
            )
    return result


def write_run_preview(
    path: str | Path,
    run: HarvestRun,
    scene: Scene,
    fps: float = 5.0,
    speed: float = 4.0,
    orchard: Orchard | None = None,
) -> Path:
    """Write the meshcat HTML preview of a run (fruit disappear when picked).

    Args:
        path: Output ``.html`` file.
        run: The simulated run.
        scene: Scene to draw (the ground truth).
        fps: Animation samples per simulated second.
        speed: Simulated seconds per second of playback.
        orchard: If given, fruit are coloured by kind (pear yellow-green, apple red).

    Returns:
        The written path.
    """
    from harvest_plan.app.preview import PreviewRun, write_preview

    t, q = run.sample(1.0 / (4.0 * fps))
    names = set(scene.names)
    hidden = {name: t_s for name, t_s in run.picked_at_s.items() if name in names}
    traces = tuple(f"{arm}_ee_tip" for arm in run.timelines)
    colours = {}
    if orchard is not None:
        colours = {
            f"fruit_{i}": (0xC8C83C if kind == "pear" else 0xD23C28)
            for i, kind in enumerate(orchard.fruit_kind)
        }
    return write_preview(
        path,
        run.robot,
        scene,
        PreviewRun(t, q, hidden, traces),
        fps=fps,
        playback_speed=speed,
        fruit_colors=colours,
    )


# --- a whole row -----------------------------------------------------------------------------


@dataclass(frozen=True)
class RowDemoConfig:
    """What to simulate in row mode (the default of ``harvest-plan demo``).

    Attributes:
        seed: Row seed (also the executive's base seed and the renders' noise).
        row_length_m: Row length, m (bays of about 1.8 m).
        kind: ``"pear"``, ``"apple"`` or ``"mixed"``.
        targets: ``"perception"`` or ``"ground-truth"`` (as :class:`DemoConfig`).
        executive: Executive parameters.
        harvest: Row-harvest parameters (platform, stop grid, re-perception …).
        max_stops: Stop after this many stops (``None``: the harvest's own bound).
        uncertain_score_threshold: As :class:`DemoConfig`.
        preview_fps: Samples per simulated second of the HTML animation.
        preview_speed: Simulated seconds per second of playback.
    """

    seed: int = 0
    row_length_m: float = 2.7
    kind: str = "pear"
    targets: str = "perception"
    executive: ExecutiveParams = field(default_factory=ExecutiveParams)
    harvest: RowHarvestParams = field(default_factory=RowHarvestParams)
    max_stops: int | None = None
    uncertain_score_threshold: float | None = 0.1
    preview_fps: float = 2.0
    preview_speed: float = 8.0


@dataclass
class RowDemoResult:
    """Outputs of :func:`run_row_demo`.

    Attributes:
        run: The row run.
        report: Its report.
        targets_source: Where the targets came from.
        report_path: Written JSON report (``None`` if not written).
        preview_path: Written HTML preview (``None`` if not written).
    """

    run: RowRun
    report: RowReport
    targets_source: str
    report_path: Path | None = None
    preview_path: Path | None = None


def row_perceiver(
    row: Row, robot: DualArmRobot, cfg: RowDemoConfig, source: str
) -> Callable[[float, frozenset[int]], StopObservation]:
    """The row harvest's ``perceive(x, picked)``: the four cameras at a stop, or the truth.

    Perception renders the row's fruit still there (``picked`` left out) from the platform at
    ``x``; a new render seed per look. Ground truth returns every real fruit still there
    within 0.8 m of the platform along x (about what the cameras see), score 1.
    """
    looks = [0]

    def perceive(x: float, picked: frozenset[int]) -> StopObservation:
        t0 = time.perf_counter()
        view, idx = row.view(x, cfg.harvest.view_half_width_m)
        gone = np.isin(idx, np.fromiter(picked, dtype=np.int64, count=len(picked)))
        if source != "perception":
            obs = [
                Observation(c, float(r), 1.0)
                for c, r, g in zip(view.fruit_centre, view.fruit_radius, gone, strict=True)
                if not g and abs(c[0]) <= 0.8
            ]
            return StopObservation(obs, [], time.perf_counter() - t0)
        looks[0] += 1
        clouds: list[np.ndarray] = []
        fruits, unsure = perceive_observations(
            view,
            robot,
            cfg.seed * 1000 + looks[0],
            cfg.uncertain_score_threshold,
            gone,
            points_out=clouds if cfg.harvest.occupancy is not None else None,
            fruit_coloured_points=(
                cfg.harvest.occupancy is not None
                and cfg.harvest.occupancy.points == "fruit-coloured"
            ),
        )
        to_obs = [Observation(f.centre_m, float(f.radius_m), float(f.score)) for f in fruits]
        un_obs = [Observation(f.centre_m, float(f.radius_m), float(f.score)) for f in unsure]
        points = np.vstack(clouds) if clouds else None
        return StopObservation(to_obs, un_obs, time.perf_counter() - t0, points)

    return perceive


def run_row_demo(
    config: RowDemoConfig | None = None,
    *,
    out_dir: str | Path | None = "out",
    robot: DualArmRobot | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    write_preview: bool = True,
) -> RowDemoResult:
    """Harvest a whole simulated row and write its report and preview.

    Args:
        config: What to simulate.
        out_dir: Folder for ``report.json`` and ``preview.html`` (``None``: write nothing).
        robot: The robot (default :meth:`DualArmRobot.default`).
        progress: ``progress(stage, fruit attempted, fruit known)``; stages perceive, plan,
            execute, audit (the report's reachability), preview.
        write_preview: Also write the HTML preview.

    Returns:
        The run, its report and the paths written.

    Raises:
        InvalidInputError: On an unknown targets mode, or perception without its package.
    """
    cfg = config or RowDemoConfig()
    as_choice("targets", cfg.targets, TARGET_SOURCES)
    source = check_targets(cfg.targets)
    robot = robot or DualArmRobot.default()
    row = generate_row(seed=cfg.seed, length_m=cfg.row_length_m, kind=cfg.kind)
    harvest = cfg.harvest
    if cfg.max_stops is not None:
        harvest = replace(harvest, max_stops=int(cfg.max_stops))
    params = replace(cfg.executive, seed=cfg.seed)
    harvester = RowHarvester(robot, row, PlannerBackend(robot), params, harvest)
    run = harvester.run(row_perceiver(row, robot, cfg, source), progress=progress)
    attempted = len(run.attempts)  # map fruit the executive tried (the bar's count)
    if progress is not None:
        progress("audit", attempted, attempted)
    report = harvester.report(run, source)
    result = RowDemoResult(run, report, source)
    if out_dir is not None:
        out = Path(out_dir)
        result.report_path = report.to_json(out / "report.json")
        if write_preview:
            if progress is not None:
                progress("preview", attempted, attempted)
            result.preview_path = write_row_preview(
                out / "preview.html", run, cfg.preview_fps, cfg.preview_speed
            )
    return result


def preview_run_kwargs(fields: set[str], extra: dict[str, Any]) -> dict[str, Any]:
    """The optional :class:`PreviewRun` arguments this preview module knows of.

    ``platform_poses``, ``actions`` and ``picked_by`` are passed only where
    ``dataclasses.fields(PreviewRun)`` has them (they arrive with the preview's overlay), so
    the demo works with the preview module before and after that change.
    """
    return {k: v for k, v in extra.items() if k in fields}


def write_row_preview(path: str | Path, run: RowRun, fps: float = 2.0, speed: float = 8.0) -> Path:
    """Write the meshcat HTML preview of a row run (the platform moves between stops).

    The scene is the whole row in the row frame; the robot's ``world`` follows the platform
    (``PreviewRun.platform_poses``) where the preview supports it, else it stays at x = 0.

    Returns:
        The written path.
    """
    import dataclasses

    from harvest_plan.app.preview import PreviewRun, write_preview

    row = run.row
    scene = row.stop_scene(0.0, half_width_m=row.length_m + 2.0)
    t, q, poses = run.sample(1.0 / (4.0 * fps))
    hidden = {row.fruit_name(i): v[2] for i, v in run.picked.items()}
    actions: dict[str, list[tuple[float, float, str]]] = {}
    for arm, tl in run.timelines.items():
        acts = [
            (s.t0_s, s.t1_s, f"{s.kind} {s.target}" if s.target else s.kind)
            for s in tl.segments
            if s.kind != "wait"
        ]
        acts += [(t0, t1, "travel") for t0, t1, _, _ in run.platform]
        actions[arm] = sorted(acts)
    extra = {
        "platform_poses": poses,
        "actions": actions,
        "picked_by": {row.fruit_name(i): v[1] for i, v in run.picked.items()},
    }
    names = {f.name for f in dataclasses.fields(PreviewRun)}
    colours = {
        row.fruit_name(i): (0xC8C83C if kind == "pear" else 0xD23C28)
        for i, kind in enumerate(row.geometry.fruit_kind)
    }
    traces = tuple(f"{arm}_ee_tip" for arm in run.timelines)
    prun = PreviewRun(t, q, hidden, traces, **preview_run_kwargs(names, extra))
    return write_preview(
        path, run.robot, scene, prun, fps=fps, playback_speed=speed, fruit_colors=colours
    )
