"""Placement state of a room under construction: floor footprints, wall spans, surfaces.

``RoomBuilder`` keeps walkable gaps (``CLEAR``) between separate pieces of furniture, keeps
wall-mounted things off tall furniture, and offers helpers that place an object against a
wall, free in the room, on a furniture top or on a wall. It counts the geom slots its
objects take from each pool of ``mjcf.POOLS`` and refuses an object that would overflow
one, so every room it builds fits the shared slot structure. Wall sides: 0 south
(y = -D/2), 1 north, 2 west (x = -W/2), 3 east; u is the position along a wall.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from .catalog import (CATEGORY_ID, CEILING_RGBA, CELL_SIZE, CLUTTER, FURNITURE, FLOOR_RGBA,
                      ROOM_SIDES, TARGETS, WALL_HEIGHT, WALL_RGBA, WALL_THICKNESS, spec_of)
from .errors import SceneBuildError
from .layout import Frame, Obj, Part, Room
from .mjcf import POOLS, SlotOverflow, pool_of
from .parts import Look, draw_look, furniture_parts, object_parts

CLEAR = 0.7                 # walkable gap kept between separate pieces of furniture
SEGMENT = 1.0               # longest wall segment
TOUCH = 0.05                # a gap to a wall this narrow counts as standing against it


@dataclass
class _Surface:
    rect: tuple[float, float, float, float]
    z: float
    owner: int
    items: list = field(default_factory=list)


@dataclass
class _Footprint:
    rect: tuple[float, float, float, float]
    top: float
    group: int


def _gap(a, b):
    dx = max(b[0] - a[2], a[0] - b[2], 0.0)
    dy = max(b[1] - a[3], a[1] - b[3], 0.0)
    return float(np.hypot(dx, dy))


def _overlap(a, b, eps=1e-6):
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def footprint(parts, solid_only=True):
    ps = [p for p in parts if p.solid or not solid_only]
    if not ps:
        return None
    lo = np.min([p.lo for p in ps], axis=0)
    hi = np.max([p.hi for p in ps], axis=0)
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])), float(hi[2])


class RoomBuilder:
    """Placement state of one room under construction."""

    def __init__(self, room_type: str, rng: np.random.Generator):
        self.room_type = room_type
        self.rng = rng
        lo, hi = ROOM_SIDES[room_type]
        steps = np.arange(lo, hi + 1e-9, CELL_SIZE)
        self.width = float(rng.choice(steps))
        self.depth = float(rng.choice(steps))
        self.objects: list[Obj] = []
        self.footprints: list[_Footprint] = []
        self.surfaces: list[_Surface] = []
        self.wall_items: dict[int, list] = {s: [] for s in range(4)}
        self._group = 0
        self.floor_items: list = []
        self.capacity = {pool: n for pool, _shape, _solid, n in POOLS
                         if pool not in ("floor", "ceiling", "wall")}
        self.used: Counter = Counter()

    # --- geometry of the walls -------------------------------------------------------
    def wall_length(self, side: int) -> float:
        return self.width if side < 2 else self.depth

    def wall_frame(self, side: int, u: float, offset: float) -> Frame:
        """Frame whose back edge lies ``offset`` in front of wall ``side`` at position u."""
        W, D = self.width / 2, self.depth / 2
        return (Frame(u, -D + offset, 0), Frame(u, D - offset, 1),
                Frame(-W + offset, u, 2), Frame(W - offset, u, 3))[side]

    def _wall_dist(self, rect):
        W, D = self.width / 2, self.depth / 2
        return (rect[1] + D, D - rect[3], rect[0] + W, W - rect[2])

    def _wall_u(self, side, rect):
        return (rect[0], rect[2]) if side < 2 else (rect[1], rect[3])

    def new_group(self) -> int:
        self._group += 1
        return self._group

    # --- checks ----------------------------------------------------------------------
    def fits(self, rect, top, group, clearance=CLEAR) -> bool:
        """Whether a floor footprint fits: inside, off other groups, off low wall items."""
        W, D = self.width / 2, self.depth / 2
        if rect[0] < -W - 1e-6 or rect[2] > W + 1e-6 or rect[1] < -D - 1e-6 or rect[3] > D + 1e-6:
            return False
        for wd in self._wall_dist(rect):
            if TOUCH < wd < clearance:
                return False
        for fp in self.footprints:
            if fp.group == group:
                if _overlap(rect, fp.rect):
                    return False
                continue
            if _overlap(rect, fp.rect) or _gap(rect, fp.rect) < clearance:
                return False
        for side, wd in enumerate(self._wall_dist(rect)):
            if wd > 0.35:
                continue
            u0, u1 = self._wall_u(side, rect)
            for (a, b, z0, _z1) in self.wall_items[side]:
                if a < u1 and u0 < b and z0 < top - 0.02:
                    return False
        return True

    def wall_free(self, side, u0, u1, z0, z1, margin=0.1) -> bool:
        L = self.wall_length(side) / 2
        if u0 < -L + 0.05 or u1 > L - 0.05:
            return False
        for (a, b, c, d) in self.wall_items[side]:
            if a - margin < u1 and u0 < b + margin and c - margin < z1 and z0 < d + margin:
                return False
        for fp in self.footprints:
            if self._wall_dist(fp.rect)[side] > 0.35:
                continue
            a, b = self._wall_u(side, fp.rect)
            if a < u1 and u0 < b and fp.top > z0 + 0.02:
                return False
        return True

    # --- slot pools and looks ---------------------------------------------------------
    def affords(self, *part_lists) -> bool:
        """Whether objects of these parts still fit every slot pool."""
        need = Counter(pool_of(p) for parts in part_lists for p in parts)
        return all(self.used[k] + n <= self.capacity[k] for k, n in need.items())

    def look(self, name: str, variants=None, dims=None) -> Look:
        """Draw an instance of target or clutter kind ``name`` (``parts.draw_look``)."""
        spec = spec_of(name)
        return draw_look(spec, self.rng, variants, dims)

    # --- adding things ---------------------------------------------------------------
    def _append(self, obj: Obj) -> int:
        if not self.affords(obj.parts):
            raise SlotOverflow(f"{self.room_type}: {obj.name} does not fit the slot pools "
                               f"(used {dict(self.used)}); check affords() before adding")
        self.used.update(pool_of(p) for p in obj.parts)
        self.objects.append(obj)
        return len(self.objects) - 1

    def add(self, obj: Obj, group: int | None = None, reserve=None) -> int:
        """Append an object; its solid parts (or ``reserve``) become a floor footprint."""
        idx = self._append(obj)
        fp = reserve if reserve is not None else footprint(obj.parts)
        if fp is not None:
            self.footprints.append(_Footprint(fp[0], fp[1], group if group is not None else
                                              self.new_group()))
        return idx

    def add_surface(self, owner: int, rect, z):
        self.surfaces.append(_Surface(rect, z, owner))

    def top_surface(self, owner: int, part: Part, inset=0.0):
        lo, hi = part.lo, part.hi
        self.add_surface(owner, (lo[0] + inset, lo[1] + inset, hi[0] - inset, hi[1] - inset), hi[2])

    def register_wall_item(self, side, u, w, z0, z1):
        self.wall_items[side].append((u - w / 2, u + w / 2, z0, z1))

    # --- placement helpers -----------------------------------------------------------
    def try_against_wall(self, make, w, d, sides=None, tries=30, group=None, clearance=CLEAR,
                         corner=False, offset=0.0):
        """Place ``make(frame) -> parts`` of footprint w x d against a wall; returns frame."""
        sides = list(range(4)) if sides is None else list(sides)
        for _ in range(tries):
            side = int(self.rng.choice(sides))
            L = self.wall_length(side) / 2
            if w > 2 * L:
                continue
            if corner:
                u = float(self.rng.choice([-L + w / 2, L - w / 2]))
            else:
                u = float(self.rng.uniform(-L + w / 2, L - w / 2))
            fr = self.wall_frame(side, u, offset)
            centre = Frame(*fr.point(0, d / 2), fr.facing)
            parts = make(centre)
            if not self.affords(parts):
                return None
            # the whole object's extent: it must touch the wall or keep clear of it
            got = footprint(parts, solid_only=False)
            g = group if group is not None else -1
            if self.fits(got[0], got[1], g, clearance):
                return centre, parts, side, u
        return None

    def try_free(self, make, half_extent, tries=40, group=None, margin=CLEAR, clearance=CLEAR):
        """Place a free-standing ``make(frame) -> parts`` away from walls and furniture."""
        W, D = self.width / 2, self.depth / 2
        for _ in range(tries):
            lo_x, hi_x = -W + margin + half_extent[0], W - margin - half_extent[0]
            lo_y, hi_y = -D + margin + half_extent[1], D - margin - half_extent[1]
            if lo_x > hi_x or lo_y > hi_y:
                return None
            x = float(self.rng.uniform(lo_x, hi_x))
            y = float(self.rng.uniform(lo_y, hi_y))
            fr = Frame(round(x, 3), round(y, 3), int(self.rng.integers(4)))
            parts = make(fr)
            if not self.affords(parts):
                return None
            rect, top = footprint(parts) or footprint(parts, solid_only=False)
            g = group if group is not None else -1
            if self.fits(rect, top, g, clearance):
                return fr, parts
        return None

    def instance(self, name, look: Look, parts, main, **kw) -> Obj:
        """The ``Obj`` of a target or clutter instance of ``look``."""
        target = name in TARGETS
        return Obj(name, CATEGORY_ID[name] if target else -1, parts, main,
                   variant=look.variant, clutter=not target, **kw)

    def place_floor_wall(self, name, sides=None, look=None, **kw):
        """Stand a target or clutter instance on the floor against a wall (solid)."""
        look = look or self.look(name)
        w, d, _h = look.dims
        spec = spec_of(name)
        got = self.try_against_wall(lambda fr: object_parts(spec, fr, 0.0, True, look)[0], w, d,
                                    sides, **kw)
        if got is None:
            return None
        fr, parts, side, u = got
        main = object_parts(spec, fr, 0.0, True, look)[1]
        return self.add(self.instance(name, look, parts, main, note="against wall")), fr

    def place_target_floor_wall(self, name, sides=None, look=None, **kw):
        return self.place_floor_wall(name, sides, look, **kw)

    def place_target_free(self, name, look=None, **kw):
        look = look or self.look(name)
        w, d, _h = look.dims
        spec = TARGETS[name]
        got = self.try_free(lambda fr: object_parts(spec, fr, 0.0, True, look)[0],
                            (max(w, d) / 2,) * 2, **kw)
        if got is None:
            return None
        fr, parts = got
        main = object_parts(spec, fr, 0.0, True, look)[1]
        return self.add(self.instance(name, look, parts, main, note="free-standing")), fr

    def place_on_surface(self, name, surfaces=None, look=None, tries=25) -> int | None:
        """Put a small target or clutter instance (or, for a FURNITURE name, a decor box) on a
        random surface (of ``surfaces`` owner indices)."""
        decor = name in FURNITURE
        if decor:
            w, d, h = FURNITURE[name].dims
        else:
            spec = spec_of(name)
            look = look or self.look(name)
            w, d, h = look.dims
            if not self.affords(object_parts(spec, Frame(0, 0, 0), 0.0, False, look)[0]):
                return None
        cands = [s for s in self.surfaces if surfaces is None or s.owner in surfaces]
        cands = [s for s in cands if s.z + h <= 2.0]
        if not cands:
            return None
        # a surface is chosen in proportion to its area, so large tops hold most things
        area = np.array([(c.rect[2] - c.rect[0]) * (c.rect[3] - c.rect[1]) for c in cands])
        for _ in range(tries):
            s = cands[int(self.rng.choice(len(cands), p=area / area.sum()))]
            facing = int(self.rng.integers(4))
            hx, hy = (w / 2, d / 2) if facing < 2 else (d / 2, w / 2)
            x0, y0, x1, y1 = s.rect
            if x1 - x0 < 2 * hx + 0.05 or y1 - y0 < 2 * hy + 0.05:
                continue
            x = round(float(self.rng.uniform(x0 + hx + 0.02, x1 - hx - 0.02)), 3)
            y = round(float(self.rng.uniform(y0 + hy + 0.02, y1 - hy - 0.02)), 3)
            r = (x - hx - 0.03, y - hy - 0.03, x + hx + 0.03, y + hy + 0.03)
            if any(_overlap(r, o) for o in s.items):
                continue
            fr = Frame(x, y, facing)
            owner = self.objects[s.owner].name
            if decor:
                parts = [fr.part("box", 0, 0, s.z + h / 2, w / 2, d / 2, h / 2,
                                 FURNITURE[name].rgba)]
                if not self.affords(parts):
                    return None
                obj = Obj(name, -1, parts, parent=s.owner, note=f"on {owner}")
            else:
                parts, main = object_parts(spec, fr, s.z, False, look)
                obj = self.instance(name, look, parts, main, parent=s.owner, note=f"on {owner}")
            s.items.append(r)
            return self._add_no_footprint(obj)
        return None

    def place_loose(self, name, look=None, tries=30) -> int | None:
        """Lay a small clutter instance on the floor near a wall (not solid: it occludes but
        does not block), off furniture footprints and other loose items."""
        spec = spec_of(name)
        look = look or self.look(name)
        w, d, _h = look.dims
        W, D = self.width / 2, self.depth / 2
        for _ in range(tries):
            side = int(self.rng.integers(4))
            L = self.wall_length(side) / 2
            if w > 2 * L - 0.1:
                continue
            u = round(float(self.rng.uniform(-L + w / 2 + 0.05, L - w / 2 - 0.05)), 3)
            wf = self.wall_frame(side, u, round(float(self.rng.uniform(0.03, 0.35)), 3))
            parts, main = object_parts(spec, Frame(*wf.point(0, d / 2), wf.facing), 0.0, False,
                                       look)
            if not self.affords(parts):
                return None
            rect, _top = footprint(parts, solid_only=False)
            if rect[0] < -W or rect[2] > W or rect[1] < -D or rect[3] > D:
                continue
            if any(_overlap(rect, fp.rect) or _gap(rect, fp.rect) < 0.03
                   for fp in self.footprints) or any(_overlap(rect, r) for r in self.floor_items):
                continue
            self.floor_items.append(rect)
            return self._add_no_footprint(self.instance(name, look, parts, main, note="on floor"))
        return None

    def _add_no_footprint(self, obj: Obj) -> int:
        return self._append(obj)

    def place_on_wall(self, name, z_center, w, h, depth, parts_fn, category=-1, sides=None,
                      tries=30, note="on wall", parent=-1, u=None, variant=""):
        """Hang a flat object on a wall; ``parts_fn(frame)`` builds it in front of the wall."""
        sides = list(range(4)) if sides is None else list(sides)
        for _ in range(tries):
            side = int(self.rng.choice(sides))
            L = self.wall_length(side) / 2
            if w + 0.1 > 2 * L:
                continue
            uu = float(self.rng.uniform(-L + w / 2 + 0.1, L - w / 2 - 0.1)) if u is None else u
            uu = round(uu, 3)
            if not self.wall_free(side, uu - w / 2, uu + w / 2, z_center - h / 2,
                                  z_center + h / 2):
                if u is not None:
                    return None
                continue
            fr = self.wall_frame(side, uu, 0.0)
            parts, main = parts_fn(Frame(*fr.point(0, depth / 2 + 0.002), fr.facing))
            if not self.affords(parts):
                return None
            self.register_wall_item(side, uu, w, z_center - h / 2, z_center + h / 2)
            obj = Obj(name, category, parts, main, parent=parent, note=note,
                      variant=variant)
            return self._add_no_footprint(obj), side, uu
        return None

    def wall_target(self, name, sides=None, u=None, z=None, parent=-1, note="on wall",
                    look=None):
        spec = TARGETS[name]
        look = look or self.look(name)
        w, d, h = look.dims
        zc = spec.mount_height if z is None else z
        return self.place_on_wall(
            name, zc, w, h, d,
            lambda fr: object_parts(spec, fr, zc - h / 2, False, look),
            category=CATEGORY_ID[name], sides=sides, u=u, parent=parent, note=note,
            variant=look.variant)

    def wall_furniture(self, name, z_center, sides=None, u=None, dims=None):
        spec = FURNITURE[name]
        w, d, h = dims if dims is not None else spec.dims

        def make(fr):
            parts = furniture_parts(name, fr, (w, d, h))
            return [Part(p.shape, (p.center[0], p.center[1], p.center[2] + z_center - h / 2),
                         p.half, p.rgba, p.solid, p.axis) for p in parts], 0
        return self.place_on_wall(name, z_center, w, h, d, make, sides=sides, u=u)

    def add_door(self, tries=40):
        """A (closed) door on a wall, with the floor in front of it kept free."""
        spec = FURNITURE["Door"]
        w, d, h = spec.dims
        for _ in range(tries):
            side = int(self.rng.integers(4))
            L = self.wall_length(side) / 2
            if w + 0.4 > 2 * L:
                continue
            u = round(float(self.rng.uniform(-L + w / 2 + 0.15, L - w / 2 - 0.15)), 3)
            fr = self.wall_frame(side, u, 0.0)
            a, c = fr.point(-w / 2 - 0.05, 0.0), fr.point(w / 2 + 0.05, 0.9)
            rect = (min(a[0], c[0]), min(a[1], c[1]), max(a[0], c[0]), max(a[1], c[1]))
            if not self.fits(rect, 0.01, -2, clearance=0.05):
                continue
            if not self.affords(furniture_parts("Door", fr)) or self.wall_furniture(
                    "Door", h / 2, sides=[side], u=u) is None:
                continue
            self.footprints.append(_Footprint(rect, 0.01, self.new_group()))
            return

    # --- finishing -------------------------------------------------------------------
    def shell(self, name: str, seed) -> Room:
        """The finished room: floor, ceiling and wall segments around the objects placed.
        Raises ``SceneBuildError`` naming the scene and object for an instance whose variant
        is not in the catalog or whose colour lies outside [0, 1]."""
        check_objects(name, self.objects)
        W, D, t = self.width, self.depth, WALL_THICKNESS
        floor = Part("box", (0.0, 0.0, -0.05), (W / 2 + t, D / 2 + t, 0.05),
                     FLOOR_RGBA[self.room_type])
        ceiling = Part("box", (0.0, 0.0, WALL_HEIGHT + 0.05), (W / 2 + t, D / 2 + t, 0.05),
                       CEILING_RGBA)
        walls = []
        rgba = WALL_RGBA[self.room_type]
        for along_x, length, fixed in ((True, W + 2 * t, -(D + t) / 2), (True, W + 2 * t, (D + t) / 2),
                                       (False, D, -(W + t) / 2), (False, D, (W + t) / 2)):
            n = int(np.ceil(length / SEGMENT - 1e-9))
            seg = length / n
            for k in range(n):
                u = -length / 2 + seg * (k + 0.5)
                if along_x:
                    walls.append(Part("box", (u, fixed, WALL_HEIGHT / 2),
                                      (seg / 2, t / 2, WALL_HEIGHT / 2), rgba, True))
                else:
                    walls.append(Part("box", (fixed, u, WALL_HEIGHT / 2),
                                      (t / 2, seg / 2, WALL_HEIGHT / 2), rgba, True))
        return Room(name, self.room_type, W, D, tuple(seed), floor, ceiling, walls,
                    list(self.objects))




def check_objects(scene: str, objects: list[Obj]) -> None:
    """Every target and clutter instance has a catalog variant; every colour is in [0, 1]."""
    for i, o in enumerate(objects):
        spec = TARGETS.get(o.name) if o.category >= 0 else CLUTTER.get(o.name) if o.clutter \
            else None
        label = f"{scene}: object {i} ({o.name}"
        if spec is not None and o.variant not in spec.variants:
            raise SceneBuildError(f"{label}): variant {o.variant!r} is not in the catalog; "
                                  f"{o.name} has {sorted(spec.variants)}")
        if (o.category >= 0 or o.clutter) and spec is None:
            raise SceneBuildError(f"{label}): not in the catalog")
        for j, p in enumerate(o.parts):
            if not all(0.0 <= v <= 1.0 for v in p.rgba):
                raise SceneBuildError(f"{label} {o.variant}, part {j}): colour "
                                      f"{tuple(p.rgba)} is outside [0, 1]")
