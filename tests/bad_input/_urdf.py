"""Small URDF texts for the bad-input tests."""

from __future__ import annotations

LIMIT = '<limit lower="-1" upper="1" velocity="1" effort="1"/>'


def link(name: str, geom: str | None = '<box size="0.05 0.05 0.05"/>') -> str:
    """A link with one collision (and visual) shape, or none."""
    if geom is None:
        return f'<link name="{name}"/>'
    shape = f'<origin xyz="0 0 0.05"/><geometry>{geom}</geometry>'
    return f'<link name="{name}"><collision>{shape}</collision><visual>{shape}</visual></link>'


def joint(name: str, parent: str, child: str, limit: str = LIMIT, jtype: str = "revolute") -> str:
    """A joint along z with an origin 0.1 m up and y as its axis."""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>{limit}</joint>'
    )


def chain(n: int, geom: str = '<box size="0.05 0.05 0.05"/>', limit: str = LIMIT) -> str:
    """A serial chain of ``n`` revolute joints and ``n + 1`` links, each with ``geom``."""
    links = "".join(link(f"l{i}", geom) for i in range(n + 1))
    joints = "".join(joint(f"j{i}", f"l{i}", f"l{i + 1}", limit) for i in range(n))
    return f'<robot name="chain">{links}{joints}</robot>'
