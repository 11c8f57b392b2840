"""A robot loaded from URDF: Pinocchio kinematics, Coal collision geometry, joint groups.

Works for any URDF with revolute, prismatic and continuous joints (a continuous joint is
modelled as revolute on [-2π, 2π] rad, without wrap-around: values are plain radians on that
interval; see :mod:`harvest_plan.robot.joint_rewrite`); floating and planar joints are refused.

Collision pairs are all pairs of geometry objects on different links, minus pairs rigidly
attached to the same joint, minus the disabled link pairs:

- with an SRDF, exactly its ``disable_collisions`` entries (as MoveIt: the SRDF is the whole
  allowed-collision matrix; adjacent links, pairs that never or always collide — see
  :mod:`harvest_plan.robot.collision_matrix`);
- without one, the *adjacent* link pairs (parent and child of one joint, fixed joints walked
  through to the nearest link with geometry), the rule MoveIt's Setup Assistant always applies:
  meshes of neighbouring links touch at the joint, so checking them makes most or all
  configurations invalid. ``disable_adjacent`` changes either default.

Frames: configurations and poses are in the URDF root frame (``world`` for our robot).
"""

from __future__ import annotations

import functools
import logging
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import numpy.typing as npt
import pinocchio as pin

from harvest_plan._validation import as_array
from harvest_plan.exceptions import InvalidInputError, JointLimitError, RobotModelError
from harvest_plan.paths import default_package_dirs
from harvest_plan.robot.adjacency import adjacent_link_pairs_of
from harvest_plan.robot.joint_rewrite import rewrite_joints
from harvest_plan.robot.mesh_errors import mesh_error
from harvest_plan.robot.mimic import lock_mimic_joints
from harvest_plan.robot.srdf import read_srdf_disabled_pairs, read_srdf_groups
from harvest_plan.robot.urdf_check import (
    MAX_URDF_BYTES,
    check_built_collision_model,
    check_urdf,
    decode_urdf,
)
from harvest_plan.robot.zero_area import drop_zero_area_triangles

__all__ = ["JointGroup", "Robot", "disable_cached_gjk_guess", "frame_index"]

log = logging.getLogger(__name__)

#: Default joint acceleration limit (URDF has no such field), rad/s². The value of
#: Universal Robots' own MoveIt configuration (``ur_moveit_config/config/joint_limits.yaml``
#: of the Universal_Robots_ROS2_Driver: ``max_acceleration: 5.0`` for every joint, "chosen
#: conservatively"; the controller itself limits torques, not accelerations).
DEFAULT_ACCELERATION_RAD_S2 = 5.0


@dataclass(frozen=True)
class JointGroup:
    """A set of 1-DoF joints planned together (e.g. one arm).

    Attributes:
        name: Group name (``"upper"``, ``"lower"``, ``"both"``, ``"all"``, …).
        joint_names: Joint names in configuration order.
        q_indices: (k,) indices of these joints in the full configuration ``q``.
        lower: (k,) lower position limits, rad (m for prismatic).
        upper: (k,) upper position limits, rad.
        velocity: (k,) velocity limits, rad/s.
        acceleration: (k,) acceleration limits, rad/s² (a default: URDF has none).
    """

    name: str
    joint_names: tuple[str, ...]
    q_indices: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def dof(self) -> int:
        """Number of joints in the group."""
        return len(self.joint_names)

    def check(self, q: npt.ArrayLike, what: str = "configuration") -> np.ndarray:
        """Validate a group configuration: shape, finiteness, limits.

        Args:
            q: (dof,) joint values, rad.
            what: Name used in error messages (``"start"``, ``"goal"``, …).

        Returns:
            q as a float64 array.

        Raises:
            InvalidInputError: wrong length or NaN/inf.
            JointLimitError: outside the joint limits (a subclass of InvalidInputError).
        """
        arr = as_array(what, q, finite=False)
        if arr.shape != (self.dof,):
            raise InvalidInputError(
                f"{what} must have {self.dof} values for group {self.name!r} "
                f"({', '.join(self.joint_names)}), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"{what} contains NaN or inf: {arr}")
        out = (arr < self.lower - 1e-9) | (arr > self.upper + 1e-9)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise JointLimitError(
                f"{what} joint {self.joint_names[i]} = {arr[i]:.4f} is outside its limits "
                f"[{self.lower[i]:.4f}, {self.upper[i]:.4f}]",
                joint=self.joint_names[i],
                value=float(arr[i]),
                lower=float(self.lower[i]),
                upper=float(self.upper[i]),
            )
        return arr


def frame_index(model: pin.Model, name: str) -> int:
    """Index of frame ``name``: its link (BODY) frame when a joint frame has the same name.

    A URDF may name a joint like its child link (example-robot-data's z1 does), and
    Pinocchio's ``getFrameId(name)`` then raises "several frames match".

    Raises:
        RobotModelError: no frame of that name.
    """
    if not isinstance(name, str) or not model.existFrame(name):
        raise RobotModelError(f"no frame {name!r} in the robot model")
    if model.existFrame(name, pin.FrameType.BODY):
        return int(model.getFrameId(name, pin.FrameType.BODY))
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    return int(matches[0])


def disable_cached_gjk_guess(gdata: pin.GeometryData) -> None:
    """Make every collision request of ``gdata`` start GJK from the default guess.

    Coal 3.0.3 with its cached GJK guess (warm start from the previous query, on by default in
    Pinocchio's requests) once reported a forearm capsule and the end-effector cylinder apart
    although they overlapped by 9 mm (1 of 20,000 random states, depending on the previous
    state checked); without the cache the verdict is repeatable.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in gdata.collisionRequests:
            req.enable_cached_gjk_guess = False
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess


class Robot:
    """Kinematic and collision model of a robot from URDF.

    Attributes:
        urdf_path: Source URDF file (None when built from a string).
        urdf_xml: The URDF text (passed to the compiled core).
        package_dirs: Directories resolving ``package://`` mesh URIs.
        model: Pinocchio kinematic model.
        collision_model: Coal collision geometry (exact meshes) with active pairs set.
        visual_model: Visual geometry, loaded on first use (only previews need it; the UR
            meshes take ~0.5 s, which a planning call would otherwise pay every time).
        groups: Joint groups by name; always holds ``"all"`` (every 1-DoF joint except
            mimic drivers).
        srdf_unloaded: SRDF groups left out because they name a joint, link or group the
            URDF lacks (group name → the reason); :meth:`group` refuses them with it.
        disabled_link_pairs: Sorted link-name pairs never checked for collision.
        adjacent_disabled: Whether the adjacent link pairs are among them (the default rule
            without an SRDF; see the module docstring).
        continuous_joints: Joints of the URDF that are continuous, modelled as revolute on
            [-2π, 2π] rad.
    """

    def __init__(
        self,
        urdf_xml: str,
        package_dirs: Sequence[str] | None = None,
        disabled_link_pairs: Iterable[tuple[str, str]] | None = None,
        groups: Mapping[str, Sequence[str]] | None = None,
        urdf_path: Path | None = None,
        *,
        disable_adjacent: bool | None = None,
        mimic_driver_values: Mapping[str, float] | None = None,
    ) -> None:
        """Build the models from URDF text; prefer :meth:`from_urdf` for files.

        The text is checked first (:func:`harvest_plan.robot.urdf_check.check_urdf`: tree
        structure, size, finite and positive geometry and limits), so what Pinocchio cannot
        model is refused with a :class:`RobotModelError` instead of loading without it.

        Args:
            urdf_xml: The URDF text.
            package_dirs: Folders resolving ``package://`` and relative mesh paths.
            disabled_link_pairs: Link pairs never checked (e.g. an SRDF's). None: none given.
            groups: Optional joint groups, name → joint names (non-empty, no repeats).
            urdf_path: Where the text came from (for messages).
            disable_adjacent: Also disable the adjacent link pairs (module docstring). None
                (default): only when ``disabled_link_pairs`` is None.
            mimic_driver_values: Mimic driver joint → the value it is held at, rad or m (e.g.
                a gripper held open); the others are held at their neutral value
                (:mod:`harvest_plan.robot.mimic`).
        """
        if not isinstance(urdf_xml, str):
            raise RobotModelError(f"urdf_xml must be a str, got {type(urdf_xml).__name__}")
        checked = check_urdf(
            urdf_xml, f"URDF {urdf_path}" if urdf_path is not None else "URDF string"
        )
        if isinstance(package_dirs, str | Path):
            raise RobotModelError(
                f"package_dirs must be a list of folders, got one {type(package_dirs).__name__} "
                f"({str(package_dirs)!r}); pass [{str(package_dirs)!r}]"
            )
        self.urdf_path = urdf_path
        urdf_xml, rewrites = rewrite_joints(urdf_xml)
        self.continuous_joints: tuple[str, ...] = rewrites.continuous
        urdf_xml, followers = lock_mimic_joints(urdf_xml, mimic_driver_values)
        # continuous joints revolute, mimic followers fixed: the text every model is built from
        self.urdf_xml = urdf_xml
        #: Mimic follower joint → its driver; drivers stay at their held value (not planned).
        self.mimic_followers: dict[str, str] = followers
        #: Mimic driver → the value it is held at (given ones; the rest sit at neutral).
        self.mimic_driver_values: dict[str, float] = {
            k: float(v) for k, v in (mimic_driver_values or {}).items()
        }
        self.package_dirs = (
            tuple(str(d) for d in package_dirs) if package_dirs else tuple(default_package_dirs())
        )
        try:
            self.model = pin.buildModelFromXML(urdf_xml)
            self.collision_model = pin.buildGeomFromUrdfString(
                self.model,
                urdf_xml,
                pin.GeometryType.COLLISION,
                package_dirs=list(self.package_dirs),
            )
        except (RuntimeError, ValueError) as e:
            where = urdf_path or "URDF string"
            mesh = mesh_error(urdf_xml, e, f"cannot build a model from {where}", self.package_dirs)
            raise RobotModelError(mesh or f"cannot build a model from {where}: {e}") from e
        check_built_collision_model(
            checked, self.model, self.collision_model, f"URDF {urdf_path or 'string'}"
        )
        drop_zero_area_triangles(self.model, self.collision_model, f"URDF {urdf_path or 'string'}")
        for j in range(1, self.model.njoints):
            if self.model.joints[j].nq != 1 or self.model.joints[j].nv != 1:
                raise RobotModelError(
                    f"joint {self.model.names[j]!r} ({self.model.joints[j].shortname()}) has "
                    f"nq={self.model.joints[j].nq}; only 1-DoF joints are supported"
                )
        for jn in rewrites.no_effort:  # urdfdom needs an effort; Pinocchio's "none" is inf
            self.model.effortLimit[self.model.idx_vs[self.model.getJointId(jn)]] = np.inf
        links = {f.name for f in self.model.frames if f.type == pin.FrameType.BODY}
        pairs = {(min(a, b), max(a, b)) for a, b in disabled_link_pairs or ()}
        unknown = sorted({n for p in pairs for n in p} - links)
        if unknown:
            log.warning("disabled collision pairs name unknown links (ignored): %s", unknown)
        if disable_adjacent is None:
            disable_adjacent = disabled_link_pairs is None
        self.adjacent_disabled = bool(disable_adjacent)
        if disable_adjacent:
            with_geometry = {
                str(self.model.frames[go.parentFrame].name)
                for go in self.collision_model.geometryObjects
            }
            adjacent = adjacent_link_pairs_of(urdf_xml, with_geometry)
            log.info(
                "%s: %d adjacent link pairs (parent/child of one joint) not checked for "
                "collision%s",
                urdf_path or "URDF string",
                len(adjacent - pairs),
                "" if disabled_link_pairs is None else ", besides the given disabled pairs",
            )
            pairs |= adjacent
        else:
            log.info(
                "%s: collision pairs: only the %d given disabled link pairs are skipped",
                urdf_path or "URDF string",
                len(pairs),
            )
        self.disabled_link_pairs = frozenset(pairs)
        self._data = self.model.createData()
        self._set_collision_pairs()
        self._geom_data = pin.GeometryData(self.collision_model)
        disable_cached_gjk_guess(self._geom_data)
        self.groups: dict[str, JointGroup] = {}
        self.srdf_unloaded: dict[str, str] = {}
        self._held_warned: set[str] = set()  # mimic drivers check_full has warned about
        drivers = set(followers.values())
        for d in sorted(drivers):
            held = sorted(f for f, dd in followers.items() if dd == d)
            at = (
                f"{self.mimic_driver_values[d]:g} (mimic_driver_values)"
                if d in self.mimic_driver_values
                else "its neutral value"
            )
            log.warning(
                "joint %r is left out of group 'all' and cannot be planned: it drives mimic "
                "joint(s) %s, which are locked as fixed where it puts them, so it is held at %s",
                d,
                held,
                at,
            )
        all_joints = [
            self.model.names[j] for j in range(1, self.model.njoints)
            if self.model.names[j] not in drivers
        ]  # fmt: skip
        self.groups["all"] = self._make_group("all", all_joints, allow_empty=True)
        for name, joints in (groups or {}).items():
            self.groups[name] = self._make_group(name, joints)

    @functools.cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the URDF (built on first use)."""
        try:
            return pin.buildGeomFromUrdfString(
                self.model,
                self.urdf_xml,
                pin.GeometryType.VISUAL,
                package_dirs=list(self.package_dirs),
            )
        except (RuntimeError, ValueError) as e:
            where = f"cannot build the visual model of {self.urdf_path or 'URDF string'}"
            mesh = mesh_error(self.urdf_xml, e, where, self.package_dirs, "visual")
            raise RobotModelError(mesh or f"{where}: {e}") from e

    @classmethod
    def from_urdf(
        cls,
        urdf_path: str | Path,
        package_dirs: Sequence[str] | None = None,
        srdf_path: str | Path | None = None,
        groups: Mapping[str, Sequence[str]] | None = None,
        *,
        disable_adjacent: bool | None = None,
        mimic_driver_values: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a robot from a URDF file, honouring an SRDF's ``disable_collisions``.

        Args:
            urdf_path: URDF file.
            package_dirs: Directories resolving ``package://`` URIs; defaults to the
                example-robot-data share folder. The URDF's own folder is searched after
                them, so a mesh ``filename`` relative to the URDF file (as exporters such as
                onshape-to-robot write them) resolves there, wherever the process runs.
            srdf_path: Optional SRDF; exactly its ``disable_collisions`` pairs are not checked
                (as in MoveIt), and its ``<group>`` elements become joint groups (their
                joints a planner can move; :mod:`harvest_plan.robot.srdf`) unless
                ``groups`` names the same group. A group that names a joint, link or group
                the URDF lacks is not loaded (a warning says why, and :meth:`group` refuses
                it with that reason): the robot's other groups stay usable, as in MoveIt,
                which drops the missing member instead. Without it the adjacent link pairs
                (parent/child of one joint) are not checked, the rule MoveIt's Setup
                Assistant always applies.
            groups: Optional joint groups, name → joint names (non-empty, no repeats).
            disable_adjacent: True: disable the adjacent pairs also with an SRDF; False: not
                even without one (every pair on different joints is checked). None (default):
                only without an SRDF.
            mimic_driver_values: As in :class:`Robot` (a gripper held open, say).

        Raises:
            RobotModelError: missing, malformed or unmodellable URDF (see
                :mod:`harvest_plan.robot.urdf_check`), bad SRDF, unsupported joints.
        """
        path = Path(urdf_path)
        try:
            if path.stat().st_size > MAX_URDF_BYTES:
                raise RobotModelError(
                    f"URDF {path} is {path.stat().st_size} bytes; at most {MAX_URDF_BYTES} "
                    "are accepted"
                )
            xml = decode_urdf(path.read_bytes(), str(path))
        except OSError as e:
            raise RobotModelError(f"cannot read URDF {path}: {e}") from e
        disabled = read_srdf_disabled_pairs(srdf_path) if srdf_path is not None else None
        if disabled is not None and not disabled and disable_adjacent is None:
            log.warning(
                "SRDF %s has no <disable_collisions>: every link pair on different joints is "
                "checked, adjacent links included (pass disable_adjacent=True to skip those)",
                srdf_path,
            )
        dirs = package_dirs
        if not isinstance(package_dirs, str | Path):  # (one folder is refused by __init__)
            dirs = [str(d) for d in package_dirs] if package_dirs else default_package_dirs()
            if (here := str(path.resolve().parent)) not in dirs:
                dirs.append(here)
        robot = cls(
            xml,
            dirs,
            disabled,
            groups,
            urdf_path=path,
            disable_adjacent=disable_adjacent,
            mimic_driver_values=mimic_driver_values,
        )
        if srdf_path is not None:
            unloaded: dict[str, str] = {}
            srdf_groups = read_srdf_groups(srdf_path, xml, unloaded)
            for name, why in unloaded.items():
                if name not in (groups or {}) and name != "all":  # the robot's own, as below
                    log.warning("SRDF group %r is not loaded: %s", name, why)
                    robot.srdf_unloaded[name] = why
            robot._add_srdf_groups(srdf_groups, set(groups or ()))
        return robot

    def _add_srdf_groups(self, srdf: Mapping[str, Sequence[str]], given: set[str]) -> None:
        """Add the SRDF's groups, each with the joints a planner can move (logged otherwise)."""
        drivers = set(self.mimic_followers.values())
        for name, joints in srdf.items():
            if name in given or name == "all":
                log.info(
                    "SRDF group %r is not used: the robot has its own group of that name", name
                )
                continue
            movable = [j for j in joints if self.model.existJointName(j) and j not in drivers]
            # Fixed joints belong to chains and are skipped quietly, as MoveIt does.
            mimic = [j for j in joints if j in drivers or j in self.mimic_followers]
            if not movable:
                log.info(
                    "SRDF group %r has no joint a planner can move (%s); it is not a group here",
                    name,
                    f"mimic joints or their drivers {mimic}" if mimic else "fixed joints only",
                )
                continue
            if mimic:
                log.info("SRDF group %r: mimic joints and drivers %s are left out", name, mimic)
            self.groups[name] = self._make_group(name, movable)

    # ------------------------------------------------------------------ groups
    def _make_group(
        self, name: str, joint_names: Sequence[str], allow_empty: bool = False
    ) -> JointGroup:
        if isinstance(joint_names, str) or not all(isinstance(j, str) for j in joint_names):
            raise RobotModelError(
                f"group {name!r} must be a list of joint names, got {joint_names!r:.200}"
            )
        if not joint_names and not allow_empty:
            raise RobotModelError(f"group {name!r} is empty; give it at least one joint")
        repeated = sorted({j for j in joint_names if list(joint_names).count(j) > 1})
        if repeated:
            raise RobotModelError(
                f"group {name!r} names joint(s) {repeated} more than once; each joint can "
                "appear once"
            )
        idx, lo, hi, vel = [], [], [], []
        for jn in joint_names:
            if not self.model.existJointName(jn):
                valid = [self.model.names[j] for j in range(1, self.model.njoints)]
                raise RobotModelError(f"group {name!r}: no joint {jn!r}; joints are {valid}")
            if jn in self.mimic_followers.values():
                held = sorted(f for f, d in self.mimic_followers.items() if d == jn)
                raise RobotModelError(
                    f"group {name!r}: joint {jn!r} drives mimic joint(s) {held}, which are "
                    "locked where it is held; it cannot be planned"
                )
            j = self.model.getJointId(jn)
            iq = self.model.idx_qs[j]
            idx.append(iq)
            lo.append(self.model.lowerPositionLimit[iq])
            hi.append(self.model.upperPositionLimit[iq])
            vel.append(self.model.velocityLimit[self.model.idx_vs[j]])
        return JointGroup(
            name=name,
            joint_names=tuple(joint_names),
            q_indices=np.array(idx, dtype=np.int64),
            lower=np.array(lo),
            upper=np.array(hi),
            velocity=np.array(vel),
            acceleration=np.full(len(idx), DEFAULT_ACCELERATION_RAD_S2),
        )

    def group(self, joints: str | Sequence[str]) -> JointGroup:
        """A group by name, or an ad-hoc group from a list of joint names.

        Raises:
            InvalidInputError: ``joints`` is neither a name nor a sequence of names.
            RobotModelError: unknown group or joint name, an empty list, a repeated joint.
        """
        if isinstance(joints, bytes | Mapping) or not isinstance(
            joints, str | Sequence | np.ndarray
        ):
            raise InvalidInputError(
                f"joints must be a group name or a list of joint names, got "
                f"{type(joints).__name__}; groups are {sorted(self.groups)}"
            )
        if not isinstance(joints, str) and not all(isinstance(j, str) for j in joints):
            raise InvalidInputError(f"joint names must be strings, got {list(joints)!r:.200}")
        if isinstance(joints, str):
            try:
                return self.groups[joints]
            except KeyError:
                if joints in self.srdf_unloaded:
                    raise RobotModelError(
                        f"SRDF group {joints!r} was not loaded: {self.srdf_unloaded[joints]}"
                    ) from None
                raise RobotModelError(
                    f"unknown joint group {joints!r}; groups are {sorted(self.groups)}"
                ) from None
        return self._make_group("custom", list(joints))

    # --------------------------------------------------------------- geometry
    def link_of_geometry(self, index: int) -> str:
        """Name of the link (body frame) a collision geometry object belongs to."""
        go = self.collision_model.geometryObjects[index]
        return str(self.model.frames[go.parentFrame].name)

    def _set_collision_pairs(self) -> None:
        gm = self.collision_model
        gm.removeAllCollisionPairs()
        n = len(gm.geometryObjects)
        for i in range(n):
            gi = gm.geometryObjects[i]
            li = self.link_of_geometry(i)
            for j in range(i + 1, n):
                gj = gm.geometryObjects[j]
                if gi.parentJoint == gj.parentJoint:
                    continue  # rigidly attached: their relative pose never changes
                lj = self.link_of_geometry(j)
                if (min(li, lj), max(li, lj)) in self.disabled_link_pairs:
                    continue
                gm.addCollisionPair(pin.CollisionPair(i, j))

    def collision_pairs(self) -> list[tuple[int, int]]:
        """Active geometry-object index pairs of the exact collision model."""
        return [(cp.first, cp.second) for cp in self.collision_model.collisionPairs]

    def active_link_pairs(self) -> list[tuple[str, str]]:
        """Active pairs as sorted link-name pairs (what the fast model must also check)."""
        pairs = {
            tuple(sorted((self.link_of_geometry(a), self.link_of_geometry(b))))
            for a, b in self.collision_pairs()
        }
        return sorted(pairs)  # type: ignore[arg-type]

    # ------------------------------------------------------------ kinematics
    def neutral(self) -> np.ndarray:
        """The neutral configuration (all zeros for revolute joints), (nq,)."""
        return np.asarray(pin.neutral(self.model)).copy()

    def rest_configuration(self) -> np.ndarray:
        """The neutral configuration clamped into the joint limits, (nq,), rad or m.

        The default of the joints outside a query's group, and where a mimic driver is held
        (its ``mimic_driver_values`` entry when it has one).
        """
        m = self.model
        q = np.clip(self.neutral(), m.lowerPositionLimit, m.upperPositionLimit)
        for driver, value in self.mimic_driver_values.items():
            q[m.idx_qs[m.getJointId(driver)]] = value
        return q

    def check_full(self, q: npt.ArrayLike, what: str = "q_fixed") -> np.ndarray:
        """A full configuration (nq,) checked: its length, NaN/inf, the joint limits.

        A joint outside group ``"all"`` (a mimic driver) stays where the model holds it (see
        :mod:`harvest_plan.robot.mimic`): another value given for it is replaced, with a
        warning naming the joint, once per joint.

        Raises:
            InvalidInputError: wrong length or NaN/inf.
            JointLimitError: a joint of ``"all"`` outside its limits.
        """
        arr = as_array(what, q, finite=False)
        nq = self.model.nq
        if arr.shape != (nq,):
            names = ", ".join(self.model.names[1:])
            raise InvalidInputError(
                f"{what} must have nq = {nq} values, one per joint ({names}), got shape {arr.shape}"
            )
        grp = self.groups["all"]
        out = self.rest_configuration()
        out[grp.q_indices] = grp.check(arr[grp.q_indices], what)
        held = np.setdiff1d(np.arange(nq), grp.q_indices)
        warned = self._held_warned
        for i in held:
            name = self.model.names[int(i) + 1] if nq == self.model.njoints - 1 else f"q[{i}]"
            if not np.isfinite(arr[i]):
                raise InvalidInputError(f"{what} joint {name} is {arr[i]}, not a finite value")
            if abs(arr[i] - out[i]) > 1e-9 and name not in warned:
                warned.add(name)
                log.warning(
                    "%s gives joint %s = %g, but the model holds it at %g (it drives mimic "
                    "joints locked there); planning uses %g",
                    what, name, arr[i], out[i], out[i],
                )  # fmt: skip
        return out

    def full_configuration(
        self, group: JointGroup, q_group: npt.ArrayLike, q_fixed: npt.ArrayLike | None = None
    ) -> np.ndarray:
        """Embed a group configuration into a full (nq,) one; other joints from ``q_fixed``.

        ``q_fixed`` defaults to :meth:`rest_configuration` (where the mimic drivers are held).
        """
        q = self.rest_configuration() if q_fixed is None else np.array(q_fixed, dtype=np.float64)
        if q.shape != (self.model.nq,):
            raise InvalidInputError(f"q_fixed must have shape ({self.model.nq},), got {q.shape}")
        q[group.q_indices] = q_group
        return q

    def _q(self, q: npt.ArrayLike) -> np.ndarray:
        """``q`` as a finite (nq,) float array (no limit check: poses exist beyond limits)."""
        return as_array("q", q, (self.model.nq,))

    def frame_pose(self, frame: str, q: npt.ArrayLike) -> np.ndarray:
        """Pose of a frame in the URDF root frame, (4, 4), at full configuration q."""
        fid = frame_index(self.model, frame)
        pin.framesForwardKinematics(self.model, self._data, self._q(q))
        return np.asarray(self._data.oMf[fid].homogeneous).copy()

    def frame_positions(self, q: npt.ArrayLike) -> np.ndarray:
        """``(n_frames, 3)`` origins of every model frame in the URDF root frame, m, at ``q``."""
        pin.framesForwardKinematics(self.model, self._data, self._q(q))
        return np.array([M.translation for M in self._data.oMf])

    def in_collision(self, q: npt.ArrayLike, stop_at_first: bool = True) -> bool:
        """Exact (mesh) self-collision check at a full configuration, Python side."""
        qa = np.asarray(q, dtype=np.float64)
        return bool(
            pin.computeCollisions(
                self.model, self._data, self.collision_model, self._geom_data, qa, stop_at_first
            )
        )

    def colliding_link_pairs(self, q: npt.ArrayLike) -> list[tuple[str, str]]:
        """Link pairs in contact at full configuration q (exact model), for diagnostics."""
        pin.computeCollisions(
            self.model,
            self._data,
            self.collision_model,
            self._geom_data,
            np.asarray(q, dtype=np.float64),
            False,
        )
        out = []
        for k, cp in enumerate(self.collision_model.collisionPairs):
            if self._geom_data.collisionResults[k].isCollision():
                out.append((self.link_of_geometry(cp.first), self.link_of_geometry(cp.second)))
        return out
