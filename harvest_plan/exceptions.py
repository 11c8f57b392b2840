"""Exception hierarchy of harvest_plan.

Every error the package raises on purpose derives from :class:`HarvestPlanError`, so a
caller can catch one type. Messages say what was wrong and what to change. "No path
within the time limit" is *not* an error: planners report it as a result status.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any


class HarvestPlanError(Exception):
    """Root of every error raised on purpose by harvest_plan."""


class InvalidInputError(HarvestPlanError, ValueError):
    """An argument has the wrong shape, dtype, or holds NaN/inf or out-of-range values."""


class OutputPathError(InvalidInputError, OSError):
    """An output file path that cannot be written: it is a folder, or its folder is missing.

    Also the ``OSError`` a plain write would have raised.
    """


class JointLimitError(InvalidInputError):
    """A joint value lies outside its position limits (the message names joint and limits).

    Attributes:
        joint: Name of the joint (None when not given).
        value: Its value, rad (m for prismatic joints).
        lower: Its lower position limit, same unit.
        upper: Its upper position limit, same unit.
    """

    def __init__(
        self,
        message: str,
        *,
        joint: str | None = None,
        value: float | None = None,
        lower: float | None = None,
        upper: float | None = None,
    ) -> None:
        super().__init__(message)
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper


class UnreachablePoseError(HarvestPlanError):
    """No inverse-kinematics solution exists for a requested pose.

    Attributes:
        reason: Human-readable cause (e.g. "wrist centre out of reach").
    """

    def __init__(self, message: str, reason: str = "") -> None:
        super().__init__(message)
        self.reason = reason or message


class RobotModelError(HarvestPlanError):
    """A URDF/SRDF is malformed, missing, or lacks a requested joint, link or frame."""


class SceneError(HarvestPlanError):
    """A planning scene (Python or MoveIt YAML) is malformed."""


class _EndpointError(HarvestPlanError):
    """A query end (start or goal) that cannot be planned from or to.

    Attributes:
        link: Robot link in contact (None when the cause is not a collision).
        other: The other link (``kind == "robot-robot"``) or scene object
            (``"robot-scene"``) in contact; None when the cause is not a collision.
        kind: ``"robot-robot"`` or ``"robot-scene"``; None when the cause is not a collision.
        joint: Joint outside its limits (None when the cause is not the limits).
    """

    def __init__(
        self,
        message: str,
        *,
        link: str | None = None,
        other: str | None = None,
        kind: str | None = None,
        joint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.link = link
        self.other = other
        self.kind = kind
        self.joint = joint


class InvalidStartError(_EndpointError):
    """The start configuration is out of limits or in collision (see the attributes)."""


class InvalidGoalError(_EndpointError):
    """The goal configuration or pose is out of limits, unreachable or in collision."""


class PlannerError(HarvestPlanError):
    """Unknown planner or parameter name, or a planner set-up failure."""


def __getattr__(name: str) -> Any:
    """``PerceptionInputError`` is perception's own class, imported on first use.

    :mod:`perception` never imports :mod:`harvest_plan`, so the one class lives there
    (:class:`perception.errors.PerceptionInputError`, a ``ValueError``, rooted in
    :class:`perception.errors.PerceptionError`, *not* in :class:`HarvestPlanError`); this
    name is that class, so catching either catches what perception raises. It is imported
    lazily because importing :mod:`perception` loads OpenCV and torch. Without the perception
    package nothing can raise it, and the name is a placeholder subclass of
    :class:`HarvestPlanError`.
    """
    if name == "PerceptionInputError":
        global _perception_input_error
        if _perception_input_error is None:
            try:
                from perception.errors import PerceptionInputError as cls
            except ImportError:

                class cls(HarvestPlanError, ValueError):  # type: ignore[no-redef]  # noqa: N801
                    """Placeholder: the perception package is not importable."""

                cls.__name__ = cls.__qualname__ = "PerceptionInputError"
            _perception_input_error = cls
        return _perception_input_error
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_perception_input_error: type[Exception] | None = None

if TYPE_CHECKING:
    from perception.errors import PerceptionInputError as PerceptionInputError
