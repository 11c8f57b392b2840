"""harvest_plan: collision-free harvest motion planning for a dual-arm fruit-harvesting robot.

A UR5 (upper canopy) and a UR3 (lower canopy) on one body pick pears and apples on a joint
V-shaped trellis. Subpackages, from the bottom layer up: ``robot`` (URDF models, UR IK),
``scene`` (obstacles, MoveIt I/O, the orchard), ``collision`` (capsule models), ``planning``
(OMPL planners in a compiled core), ``harvest`` (grasps, harvest motions, problem sets),
``executive`` (the dual-arm harvest run), ``bench`` (the planner benchmark) and ``app`` (the
``harvest-plan`` CLI, demo and preview).

The public names are listed once, in ``__init__.pyi``; each loads its module on first use,
so ``import harvest_plan`` stays cheap. Units: metres, radians, seconds.
"""

import lazy_loader as _lazy

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
__all__ = sorted([*__all__, "__version__"])
