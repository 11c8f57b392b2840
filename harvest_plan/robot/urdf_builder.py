"""Build the dual-arm harvesting robot's URDF from example-robot-data's UR3 and UR5.

The layout (body size, arm mounting poses, end-effector size, camera poses) is a
:class:`DualArmLayout`; ``urdf/generate_dual_arm.py`` writes the default one to
``urdf/dual_arm.urdf``. Frames: ``world`` is the body frame on the ground (z up, x along
the alley, y towards the trellis); every pose here is given in ``world``, metres/radians.
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from harvest_plan.exceptions import RobotModelError
from harvest_plan.paths import example_robot_data_share
from harvest_plan.robot.urdf_check import check_urdf

__all__ = [
    "ARM_JOINTS",
    "UR_CB3_JOINT_LIMITS",
    "ArmMount",
    "DEFAULT_CAMERA_FRAMES",
    "CameraMount",
    "DualArmLayout",
    "Fixture",
    "build_dual_arm_urdf",
    "ur_urdf_path",
]

Vec3 = tuple[float, float, float]

#: UR joint names, in configuration order, without the arm prefix.
ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


def _joint_table(
    velocity_deg_s: tuple[float, ...], effort_nm: tuple[float, ...]
) -> dict[str, tuple[float, float]]:
    return {
        j: (math.radians(v), e)
        for j, v, e in zip(ARM_JOINTS, velocity_deg_s, effort_nm, strict=True)
    }


UR_CB3_JOINT_LIMITS: dict[str, dict[str, tuple[float, float]]] = {
    "ur3": _joint_table((180, 180, 180, 360, 360, 360), (56, 56, 28, 12, 12, 12)),
    "ur5": _joint_table((180,) * 6, (150, 150, 150, 28, 28, 28)),
}
"""Per UR model and joint, ``(velocity limit rad/s, effort limit N·m)`` from Universal Robots'
CB3 user manuals (UR3 and UR5, version 3.13) and their "max. joint torques" article, as
ROS-Industrial's ``ur_description/config/<model>/joint_limits.yaml`` tabulates them.

example-robot-data's ``ur3_robot.urdf`` carries the UR10's limits (2.16 rad/s and 330 N·m on
the base and shoulder, 3.2 rad/s on the wrists, where the UR3 moves its wrists at 360°/s), and
its ``ur5_robot.urdf`` rounds 180°/s to 3.15/3.2 rad/s, so the builder writes these instead
(position limits are kept from example-robot-data)."""


@dataclass(frozen=True)
class ArmMount:
    """Where one UR arm sits on the body.

    Attributes:
        prefix: Name prefix of the arm's links and joints (``"upper"``/``"lower"``).
        model: ``"ur5"`` or ``"ur3"``.
        xyz_m: Position of the arm's ``base_link`` in ``world``, m.
        rpy_rad: Orientation of ``base_link`` in ``world`` (roll, pitch, yaw), rad.
    """

    prefix: str
    model: str
    xyz_m: Vec3
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CameraMount:
    """An RGB-D camera's optical frame on the body (z forward, x right, y down).

    Attributes:
        name: Frame name, e.g. ``"cam_below_1_optical"``.
        xyz_m: Optical-frame origin in ``world``, m.
        rpy_rad: Optical-frame orientation in ``world`` (URDF roll, pitch, yaw), rad.
        housing_m: Size (x, y, z) of the camera body, a collision box in the optical frame
            right behind the origin (an Intel RealSense D435 is 90 × 25 × 25 mm); ``None``
            makes the camera a frame only.
    """

    name: str
    xyz_m: Vec3
    rpy_rad: Vec3
    housing_m: Vec3 | None = (0.09, 0.025, 0.025)


def _default_arms() -> tuple[ArmMount, ...]:
    # Both arms upright on the trellis (+y) side: the UR5 on top of the body, the UR3 on a
    # pedestal in front of it (defaults chosen by a reachability sweep of the canopy band).
    # The UR3 base sits at 0.35 m (was 0.45): the lowest canopy row (fruit at z ≈ 0.6 m,
    # y ≈ 0.88 m) needs tool0 at ≈ 0.5 m, which a shoulder at 0.6 m reached only folded; the
    # lower mount doubled the UR3's reachable fruit in the default stops (4 → 8 over seeds 0–2).
    return (
        ArmMount("upper", "ur5", (0.0, 0.05, 1.1), (0.0, 0.0, 0.0)),
        ArmMount("lower", "ur3", (0.0, 0.6, 0.35), (0.0, 0.0, 0.0)),
    )


def _default_cameras() -> tuple[CameraMount, ...]:
    # Chosen by rendering every candidate of a grid of body-mounted poses over orchard seeds
    # 10-15 and keeping the four that see the most fruit an arm can grasp (ties: the most seen
    # twice). The lowest canopy row (z ≈ 0.6 m, y ≈ 0.75-0.88 m) lies 45-56° off the vertical
    # of the upward cameras, outside the D435's 42° vertical field of view; the two cameras
    # near the chassis see it. On seeds 0-9, 129 of the 132 graspable fruit are ≥ 30 %
    # visible in some camera (the previous diagonal/side pair at z 0.9/1.2 m: 101).
    return (
        # Looking straight up (optical z = world +z) from below the canopy.
        CameraMount("cam_below_1_optical", (0.35, 0.5, 0.35), (0.0, 0.0, 0.0)),
        CameraMount("cam_below_2_optical", (-0.35, 0.5, 0.35), (0.0, 0.0, 0.0)),
        # Low on the body, diagonally up at the trellis: optical z = (0, sin 50°, cos 50°), the
        # image's long (x) axis across the canopy depth.
        CameraMount(
            "cam_diagonal_optical", (0.35, 0.25, 0.35), (0.0, math.radians(50.0), math.pi / 2)
        ),
        # Sideways at the trellis, 20° down: optical z = (0, sin 110°, cos 110°).
        CameraMount("cam_side_optical", (-0.3, 0.25, 0.9), (-math.radians(110.0), 0.0, 0.0)),
    )


#: Optical frame names of the default layout's cameras, in mounting order.
DEFAULT_CAMERA_FRAMES: tuple[str, ...] = tuple(c.name for c in _default_cameras())


@dataclass(frozen=True)
class Fixture:
    """A rigid box attached to the body (e.g. an arm pedestal).

    Attributes:
        name: Link name.
        size_m: Box size (x, y, z), m.
        xyz_m: Box centre in ``world``, m.
    """

    name: str
    size_m: Vec3
    xyz_m: Vec3


def _default_fixtures() -> tuple[Fixture, ...]:
    # The lower arm's pedestal: a slim column from the chassis up to the UR3 base (a wide
    # platform would sit right under the canopy fruit the UR3 reaches down to). 0.10 m
    # square (a steel tube under the UR3's Ø128 mm base): the lowest fruit row is picked
    # with the UR3's wrist below its base, next to the column; a 0.14 m column blocked 2 more
    # of the 132 reachable fruit of seeds 0-9 than this one.
    return (Fixture("lower_pedestal", (0.10, 0.10, 0.35), (0.0, 0.6, 0.175)),)


@dataclass(frozen=True)
class DualArmLayout:
    """Geometry parameters of the dual-arm robot.

    Attributes:
        body_size_m: Body box size (x, y, z), m; the box stands on the ground with its
            +y face at ``y = body_front_y_m``.
        body_front_y_m: y of the body's front face in ``world``, m.
        fixtures: Extra rigid boxes on the body (the UR3 pedestal), collision-checked.
        arms: The two arm mounts.
        ee_length_m: Harvesting end-effector (cylinder on ``tool0``) length along tool z, m.
        ee_radius_m: End-effector cylinder radius, m.
        cameras: Camera optical frames.
        datasheet_joint_limits: Replace example-robot-data's joint velocity and effort limits
            by the manufacturer's (:data:`UR_CB3_JOINT_LIMITS`); ``False`` keeps them.
    """

    body_size_m: Vec3 = (0.8, 0.5, 1.1)
    body_front_y_m: float = 0.2
    fixtures: tuple[Fixture, ...] = field(default_factory=_default_fixtures)
    arms: tuple[ArmMount, ...] = field(default_factory=_default_arms)
    ee_length_m: float = 0.10
    ee_radius_m: float = 0.06
    cameras: tuple[CameraMount, ...] = field(default_factory=_default_cameras)
    datasheet_joint_limits: bool = True


def ur_urdf_path(model: str) -> Path:
    """Path of example-robot-data's ``<model>_robot.urdf`` (``model`` in ``ur3``/``ur5``)."""
    path = example_robot_data_share() / "example-robot-data/robots/ur_description/urdf"
    path = path / f"{model}_robot.urdf"
    if not path.is_file():
        raise RobotModelError(f"no URDF for {model!r} at {path}; is example-robot-data installed?")
    return path


def _fmt(values: tuple[float, ...]) -> str:
    return " ".join(f"{v:.12g}" for v in values)


def _origin(parent: ET.Element, xyz: Vec3, rpy: Vec3) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))


def _fixed_joint(
    root: ET.Element, name: str, parent: str, child: str, xyz: Vec3, rpy: Vec3
) -> None:
    joint = ET.SubElement(root, "joint", name=name, type="fixed")
    _origin(joint, xyz, rpy)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)


def _shape_link(
    root: ET.Element, name: str, shape: str, attrs: dict[str, str], xyz: Vec3, rgba: str
) -> None:
    link = ET.SubElement(root, "link", name=name)
    for tag in ("visual", "collision"):
        elem = ET.SubElement(link, tag)
        _origin(elem, xyz, (0.0, 0.0, 0.0))
        geom = ET.SubElement(elem, "geometry")
        ET.SubElement(geom, shape, attrs)
        if tag == "visual":
            mat = ET.SubElement(elem, "material", name=f"{name}_material")
            ET.SubElement(mat, "color", rgba=rgba)


def _set_datasheet_limits(joint: ET.Element, model: str) -> None:
    """Overwrite a revolute joint's velocity/effort limit by :data:`UR_CB3_JOINT_LIMITS`."""
    name = joint.get("name", "")
    if joint.get("type") == "fixed":
        return
    table = UR_CB3_JOINT_LIMITS.get(model)
    if table is None:
        raise RobotModelError(
            f"no datasheet joint limits for {model!r} (known: {sorted(UR_CB3_JOINT_LIMITS)}); "
            "add its row to UR_CB3_JOINT_LIMITS or build with datasheet_joint_limits=False"
        )
    limit = joint.find("limit")
    if name not in table or limit is None:
        raise RobotModelError(f"{model} joint {name!r} has no datasheet limits or no <limit>")
    velocity, effort = table[name]
    limit.set("velocity", f"{velocity:.12g}")
    limit.set("effort", f"{effort:.12g}")


def _arm_elements(mount: ArmMount, datasheet_limits: bool = True) -> list[ET.Element]:
    """The arm's links and joints from example-robot-data, prefixed, without ee_link/world.

    With ``datasheet_limits`` the joints' velocity/effort limits are the manufacturer's.
    """
    src = ET.parse(ur_urdf_path(mount.model)).getroot()
    drop_links = {"world", "ee_link"}
    drop_joints = {"world_joint", "ee_fixed_joint"}
    out: list[ET.Element] = []
    p = mount.prefix + "_"
    for elem in src:
        if elem.tag == "link" and elem.get("name") not in drop_links:
            e = copy.deepcopy(elem)
            e.set("name", p + e.get("name", ""))
            for mat in e.iter("material"):
                if mat.get("name"):
                    mat.set("name", p + mat.get("name", ""))
            out.append(e)
        elif elem.tag == "joint" and elem.get("name") not in drop_joints:
            e = copy.deepcopy(elem)
            if datasheet_limits:
                _set_datasheet_limits(e, mount.model)
            e.set("name", p + e.get("name", ""))
            for tag in ("parent", "child"):
                ref = e.find(tag)
                if ref is None:
                    raise RobotModelError(f"joint {elem.get('name')} has no <{tag}>")
                ref.set("link", p + ref.get("link", ""))
            out.append(e)
    return out


def build_dual_arm_urdf(layout: DualArmLayout | None = None) -> str:
    """Compose the dual-arm URDF.

    Args:
        layout: Geometry parameters; the defaults when None.

    Returns:
        The URDF XML text. Meshes are referenced with ``package://example-robot-data/...``.

    Raises:
        RobotModelError: the layout gives a URDF the model cannot represent (a non-finite or
            non-positive size, two parts with one name, ...); the message names the link.
    """
    lay = layout or DualArmLayout()
    root = ET.Element("robot", name="harvest_dual_arm")
    ET.SubElement(root, "link", name="world")
    sx, sy, sz = lay.body_size_m
    _shape_link(
        root, "body", "box", {"size": _fmt(lay.body_size_m)}, (0.0, 0.0, 0.0), "0.55 0.55 0.6 1"
    )
    _fixed_joint(
        root,
        "world_body_joint",
        "world",
        "body",
        (0.0, lay.body_front_y_m - sy / 2, sz / 2),
        (0.0, 0.0, 0.0),
    )
    for fix in lay.fixtures:
        _shape_link(
            root, fix.name, "box", {"size": _fmt(fix.size_m)}, (0.0, 0.0, 0.0), "0.45 0.45 0.5 1"
        )
        _fixed_joint(root, f"{fix.name}_joint", "world", fix.name, fix.xyz_m, (0.0, 0.0, 0.0))
    for mount in lay.arms:
        p = mount.prefix + "_"
        root.extend(_arm_elements(mount, lay.datasheet_joint_limits))
        _fixed_joint(root, f"{p}mount_joint", "world", f"{p}base_link", mount.xyz_m, mount.rpy_rad)
        _shape_link(
            root,
            f"{p}ee",
            "cylinder",
            {"radius": f"{lay.ee_radius_m:.12g}", "length": f"{lay.ee_length_m:.12g}"},
            (0.0, 0.0, lay.ee_length_m / 2),
            "0.9 0.5 0.1 1",
        )
        _fixed_joint(
            root, f"{p}tool0_ee_joint", f"{p}tool0", f"{p}ee", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        )
        ET.SubElement(root, "link", name=f"{p}ee_tip")
        _fixed_joint(
            root,
            f"{p}ee_tip_joint",
            f"{p}ee",
            f"{p}ee_tip",
            (0.0, 0.0, lay.ee_length_m),
            (0.0, 0.0, 0.0),
        )
    for cam in lay.cameras:
        if cam.housing_m is None:
            ET.SubElement(root, "link", name=cam.name)
        else:
            back = (0.0, 0.0, -cam.housing_m[2] / 2)  # the lens sits at the optical origin
            _shape_link(
                root, cam.name, "box", {"size": _fmt(cam.housing_m)}, back, "0.15 0.15 0.15 1"
            )
        _fixed_joint(root, f"{cam.name}_joint", "world", cam.name, cam.xyz_m, cam.rpy_rad)
    ET.indent(root, space="  ")
    header = (
        '<?xml version="1.0"?>\n'
        "<!-- Generated by urdf/generate_dual_arm.py from example-robot-data's UR3/UR5; "
        "do not edit by hand. -->\n"
    )
    text = header + ET.tostring(root, encoding="unicode") + "\n"
    check_urdf(text, "dual-arm URDF from this DualArmLayout")  # e.g. a NaN or negative size
    return text
