"""The plain data a generated room consists of, and the 2-D frames used to place furniture.

A room is centred on the world origin; its floor is the rectangle
``[-width/2, width/2] x [-depth/2, depth/2]`` at z = 0. Every part is axis-aligned except
capsules, which lie along one world axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

SHAPES = ("box", "sphere", "capsule", "ellipsoid")
DECIMALS = 4


def quantize(x: float) -> float:
    """A float as written to MJCF (fixed decimals; -0 becomes 0)."""
    return float(f"{x:.{DECIMALS}f}") + 0.0


@dataclass(frozen=True)
class Part:
    """One geom: its shape, world centre, world AABB half extents, colour, collision flag.

    ``axis`` is the world axis ("x", "y" or "z") a capsule lies along; other shapes ignore it.
    """

    shape: str
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    solid: bool = False
    axis: str = "z"

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"unsupported geom shape {self.shape!r}; use one of {SHAPES}")
        if self.solid and self.shape != "box":
            raise ValueError("only boxes may be solid (collide with the agent)")
        if self.shape == "capsule":
            along = dict(zip("xyz", self.half))[self.axis]
            if along <= min(h for a, h in zip("xyz", self.half) if a != self.axis):
                raise ValueError(f"capsule along {self.axis} is shorter than its diameter")
        # Values as the MJCF file stores them, so generator and loader see the same numbers.
        object.__setattr__(self, "center", tuple(quantize(v) for v in self.center))
        object.__setattr__(self, "half", tuple(quantize(v) for v in self.half))

    @property
    def lo(self):
        return tuple(c - h for c, h in zip(self.center, self.half))

    @property
    def hi(self):
        return tuple(c + h for c, h in zip(self.center, self.half))


@dataclass
class Obj:
    """A placed object: a target instance (``category >= 0``), furniture or clutter (-1).

    ``variant`` names the catalog shape variant of a target or clutter instance ("" for
    furniture); ``clutter`` marks the non-target objects of ``catalog.CLUTTER``.
    """

    name: str
    category: int
    parts: list[Part]
    main: int = 0                   # index of the part that is the instance's target geom
    parent: int = -1                # index of the object it stands on or hangs from
    note: str = ""                  # free text for the MJCF comment (e.g. "on CounterTop")
    variant: str = ""
    clutter: bool = False


@dataclass
class Room:
    """A generated room: its footprint and objects, shell parts (floor, walls) apart."""

    name: str
    room_type: str
    width: float                    # along x
    depth: float                    # along y
    seed: tuple[int, ...]
    floor: Part
    ceiling: Part
    walls: list[Part]
    objects: list[Obj] = field(default_factory=list)

    @property
    def targets(self) -> list[Obj]:
        return [o for o in self.objects if o.category >= 0]

    @property
    def clutter(self) -> list[Obj]:
        return [o for o in self.objects if o.clutter]


# Facing directions (the way an object's front points): +y, -y, +x, -x.
FACINGS = ((0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0))


@dataclass(frozen=True)
class Frame:
    """An object's local floor frame: origin (world xy) at the middle of its back edge.

    Local x runs to the object's right, local y from its back towards its front.
    """

    ox: float
    oy: float
    facing: int

    @property
    def forward(self):
        return FACINGS[self.facing]

    @property
    def right(self):
        fx, fy = self.forward
        return (fy, -fx)

    def point(self, lx: float, ly: float) -> tuple[float, float]:
        rx, ry = self.right
        fx, fy = self.forward
        return (self.ox + lx * rx + ly * fx, self.oy + lx * ry + ly * fy)

    def halves(self, hx: float, hy: float) -> tuple[float, float]:
        """World (x, y) half extents of a local axis-aligned box."""
        return (hx, hy) if self.facing < 2 else (hy, hx)

    def world_axis(self, local_axis: str) -> str:
        if local_axis == "z":
            return "z"
        along_y = self.facing < 2
        if local_axis == "x":
            return "x" if along_y else "y"
        return "y" if along_y else "x"

    def part(self, shape, lx, ly, z, hx, hy, hz, rgba, solid=False, axis="z") -> Part:
        x, y = self.point(lx, ly)
        wx, wy = self.halves(hx, hy)
        return Part(shape, (x, y, z), (wx, wy, hz), rgba, solid, self.world_axis(axis))
