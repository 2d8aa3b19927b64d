"""The primitive shapes of the cell file: an obstacle's or a payload's geometry."""

import dataclasses


@dataclasses.dataclass
class BoxGeometry:
    size: list[float] = dataclasses.field(default_factory=lambda: [0.1, 0.1, 0.1])  # x, y, z (m)


@dataclasses.dataclass
class CylinderGeometry:
    radius: float = 0.05  # m
    length: float = 0.1   # m, along the shape frame's z


@dataclasses.dataclass
class SphereGeometry:
    radius: float = 0.05  # m


__all__ = ["BoxGeometry", "CylinderGeometry", "SphereGeometry"]
