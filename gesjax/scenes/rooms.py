"""The four room plans: what furniture and targets a kitchen, living room, bedroom and
bathroom get, and where (each plan fills a ``RoomBuilder``)."""

from __future__ import annotations

import numpy as np

from .catalog import CATEGORY_ID, CLUTTER, FURNITURE, SURFACE, TARGETS
from .layout import Frame, Obj, Part
from .parts import counter_parts, furniture_parts, target_parts
from .placement import CLEAR, RoomBuilder, footprint


def _chance(b: RoomBuilder, p: float) -> bool:
    return bool(b.rng.random() < p)


def _count(b: RoomBuilder, lo: int, hi: int) -> int:
    return int(b.rng.integers(lo, hi + 1))


def _plain(b: RoomBuilder, name, sides=None, dims=None, corner=False, surface=True, group=None,
           clearance=CLEAR):
    """Place a box-like piece of furniture against a wall; register its top surface."""
    spec = FURNITURE[name]
    w, d, h = dims if dims is not None else spec.dims
    got = b.try_against_wall(lambda fr: furniture_parts(name, fr, (w, d, h)), w, d, sides,
                             corner=corner, group=group, clearance=clearance)
    if got is None:
        return None
    fr, parts, side, u = got
    idx = b.add(Obj(name, -1, parts, note="against wall"), group=group)
    if surface and spec.surface:
        b.top_surface(idx, parts[0], inset=0.03)
    return idx, fr, side, u


def _dining_set(b: RoomBuilder, n_chairs: int):
    """A dining table with a matching set of chairs pulled up to it, placed free in the room
    as one group."""
    table = b.look("DiningTable", dims=(round(float(b.rng.uniform(1.1, 1.6)), 2),
                                        round(float(b.rng.uniform(0.8, 1.0)), 2), None))
    chair = b.look("Chair")
    w, d, _h = table.dims
    cd = chair.dims[1]
    seats = [(-w / 4, 0), (w / 4, 0), (-w / 4, 1), (w / 4, 1), (0, 2), (0, 3)][:6]
    order = b.rng.permutation(len(seats))[:n_chairs]

    def make(fr):
        parts, chairs = target_parts("DiningTable", fr, 0.0, True, table)[0], []
        for k in sorted(order):
            lx, side = seats[k]
            if side == 0:
                cx, cy, face = lx, -d / 2 - cd / 2 + 0.08, 0
            elif side == 1:
                cx, cy, face = lx, d / 2 + cd / 2 - 0.08, 1
            elif side == 2:
                cx, cy, face = -w / 2 - cd / 2 + 0.08, 0, 2
            else:
                cx, cy, face = w / 2 + cd / 2 - 0.08, 0, 3
            px, py = fr.point(cx, cy)
            # the chair's front faces the table: local facing in table frame -> world
            f_world = _face_world(fr, face)
            chairs.append(target_parts("Chair", Frame(px, py, f_world), 0.0, True, chair)[0])
        return parts, chairs

    def flat(fr):
        parts, chairs = make(fr)
        return parts + [p for c in chairs for p in c]

    got = b.try_free(flat, (w / 2 + cd, d / 2 + cd), group=None)
    if got is None:
        return None
    fr, _ = got
    g = b.new_group()
    table_parts, chairs = make(fr)
    t = b.add(b.instance("DiningTable", table, table_parts, 0, note="free-standing"), group=g)
    b.top_surface(t, table_parts[0], inset=0.05)
    for c in chairs:
        b.add(b.instance("Chair", chair, c, 0, note="at DiningTable"), group=g)
    return t


def _face_world(fr: Frame, local_face: int) -> int:
    """World facing index of a direction given as a facing index in frame ``fr``."""
    lx, ly = ((0, 1), (0, -1), (1, 0), (-1, 0))[local_face]
    rx, ry = fr.right
    fx, fy = fr.forward
    wx, wy = lx * rx + ly * fx, lx * ry + ly * fy
    return {(0, 1): 0, (0, -1): 1, (1, 0): 2, (-1, 0): 3}[(round(wx), round(wy))]


def _corner_plant(b: RoomBuilder):
    """A large potted plant (clutter) standing in a corner."""
    b.place_floor_wall("Plant", corner=True, look=b.look("Plant", variants=("potted",)))


def _windows(b: RoomBuilder, lo: int, hi: int):
    for _ in range(_count(b, lo, hi)):
        b.wall_target("Window")


# --- room plans --------------------------------------------------------------------------
def _kitchen(b: RoomBuilder):
    spec = FURNITURE["CounterTop"]
    cd = spec.dims[1]
    counters = []
    side1 = int(b.rng.integers(4))
    L1 = b.wall_length(side1)
    adj = [2, 3] if side1 < 2 else [0, 1]
    side2 = int(b.rng.choice(adj)) if _chance(b, 0.65) else None
    start_end = int(b.rng.integers(2))        # which corner of side1 the run starts in
    # corner between side1 and side2 must be the start corner
    if side2 is not None:
        start_end = _shared_corner(side1, side2)
    g = b.new_group()
    fridge = "first" if _chance(b, 0.5) else ("last" if _chance(b, 0.9) else None)
    kinds = ["plain", "stove", "plain", "sink", "plain", "plain"]
    b.rng.shuffle(kinds)
    pieces = (["fridge"] if fridge == "first" else []) + kinds
    u = -L1 / 2 if start_end == 0 else L1 / 2
    sgn = 1 if start_end == 0 else -1
    run_len = float(b.rng.uniform(2.2, max(2.3, L1 - 1.0)))
    pos = 0.0
    for kind in pieces + (["fridge"] if fridge == "last" else []):
        w = 0.8 if kind == "fridge" else (0.6 if kind == "stove" else
                                          0.8 if kind == "sink" else
                                          round(float(b.rng.uniform(0.6, 1.2)), 2))
        if pos + w > run_len + 0.01 and kind != "fridge":
            continue
        uc = u + sgn * (pos + w / 2)
        idx = _counter_piece(b, side1, uc, w, kind, g)
        if idx is None:
            break
        if kind != "fridge":
            counters.append(idx)
        pos += w
    if side2 is not None:
        L2 = b.wall_length(side2)
        corner_u = _corner_u(b, side2, side1)
        sgn2 = 1 if corner_u < 0 else -1
        pos = cd
        run2 = float(b.rng.uniform(1.2, max(1.3, L2 - 1.6)))
        while pos + 0.6 <= run2:
            w = round(float(b.rng.uniform(0.6, 1.2)), 2)
            idx = _counter_piece(b, side2, corner_u + sgn2 * (pos + w / 2), w, "plain", g)
            if idx is None:
                break
            counters.append(idx)
            pos += w
    b.add_door()
    for idx in list(counters):
        if _chance(b, 0.5):
            p = b.objects[idx].parts[0]
            side = _side_of(b, p)
            if side is None:
                continue
            u_c = p.center[0] if side < 2 else p.center[1]
            w = 2 * (p.half[0] if side < 2 else p.half[1])
            b.wall_furniture("Cabinet", 1.8, sides=[side], u=u_c, dims=(w, 0.35, 0.7))
    if min(b.width, b.depth) >= 4.75 and _chance(b, 0.6):
        iw, idp = round(float(b.rng.uniform(1.2, 1.8)), 2), round(float(b.rng.uniform(0.8, 1.0)), 2)
        got = b.try_free(lambda fr: furniture_parts("KitchenIsland", fr, (iw, idp, 0.9)),
                         (iw / 2, iw / 2), margin=1.0, clearance=0.9)
        if got is not None:
            fr, parts = got
            idx = b.add(Obj("KitchenIsland", -1, parts, note="free-standing"))
            b.top_surface(idx, parts[0], inset=0.04)
            counters.append(idx)
    plain = [i for i in counters if b.objects[i].name == "CounterTop"]
    for name, p in (("Microwave", 0.6), ("CoffeeMachine", 0.4), ("Toaster", 0.3)):
        if plain and _chance(b, p):
            b.place_on_surface(name, surfaces=plain)
    if _chance(b, 0.75):
        _dining_set(b, _count(b, 1, 4))
    _windows(b, 1, 2)
    if _chance(b, 0.6):
        _plain(b, "GarbageCan")
    if _chance(b, 0.35):
        _plain(b, "ShelvingUnit")
    if _chance(b, 0.3):
        _corner_plant(b)
    _shelves(b, 1, 2)
    n = {"Apple": _count(b, 1, 3), "Tomato": _count(b, 0, 2), "Bread": _count(b, 0, 1),
         "Knife": _count(b, 0, 1), "ButterKnife": _count(b, 0, 1), "Fork": _count(b, 0, 2),
         "Spoon": _count(b, 0, 1), "Potato": _count(b, 0, 2), "Plate": _count(b, 1, 2),
         "Cup": _count(b, 1, 2), "PaperTowelRoll": _count(b, 0, 1),
         "Laptop": int(_chance(b, 0.15)), "Box": int(_chance(b, 0.2))}
    for name, k in n.items():
        for _ in range(k):
            b.place_on_surface(name)
    if _chance(b, 0.2):
        b.place_target_floor_wall("Box")


def _shared_corner(side1: int, side2: int) -> int:
    """0 if side2 meets side1 at side1's low-u end, 1 at its high-u end."""
    if side1 < 2:            # side1 along x; side2 is west (2, x=-W/2) or east (3)
        return 0 if side2 == 2 else 1
    return 0 if side2 == 0 else 1


def _corner_u(b: RoomBuilder, side2: int, side1: int) -> float:
    """Position along side2 of its corner with side1."""
    L2 = b.wall_length(side2) / 2
    if side2 < 2:
        return -L2 if side1 == 2 else L2
    return -L2 if side1 == 0 else L2


def _side_of(b: RoomBuilder, p: Part):
    W, D = b.width / 2, b.depth / 2
    d = (p.lo[1] + D, D - p.hi[1], p.lo[0] + W, W - p.hi[0])
    k = int(np.argmin(d))
    return k if d[k] < 1e-3 else None


def _counter_piece(b: RoomBuilder, side, uc, w, kind, group):
    if kind == "fridge":
        spec = FURNITURE["Fridge"]
        fr = b.wall_frame(side, uc, 0.0)
        fr = Frame(*fr.point(0, spec.dims[1] / 2), fr.facing)
        parts = furniture_parts("Fridge", fr, (w, spec.dims[1], spec.dims[2]))
    else:
        d = FURNITURE["CounterTop"].dims[1]
        fr = b.wall_frame(side, uc, 0.0)
        fr = Frame(*fr.point(0, d / 2), fr.facing)
        parts = counter_parts(fr, w, kind)
    rect, top = footprint(parts)
    if not (b.fits(rect, top, group) and b.affords(parts)):
        return None
    name = "Fridge" if kind == "fridge" else "CounterTop"
    idx = b.add(Obj(name, -1, parts, note=kind if kind != "fridge" else "against wall"), group=group)
    if kind == "plain":
        b.top_surface(idx, parts[0], inset=0.03)
    return idx


def _living_room(b: RoomBuilder):
    g = b.new_group()
    sofa = b.look("Sofa", dims=(round(float(b.rng.uniform(1.7, 2.3)), 2), None, None))
    sofa_w, sofa_d, _h = sofa.dims
    got = b.try_against_wall(lambda fr: target_parts("Sofa", fr, 0.0, True, sofa)[0],
                             sofa_w + 1.2, sofa_d, group=g)
    sofa_side = None
    if got is not None:
        fr, parts, sofa_side, su = got
        parts = target_parts("Sofa", fr, 0.0, True, sofa)[0]
        s = b.add(b.instance("Sofa", sofa, parts, 0, note="against wall"), group=g)
        seat = parts[0]
        b.add_surface(s, _front_strip(fr, seat, 0.2 * sofa_d, 0.2), seat.hi[2])
        # coffee table in front, side tables beside
        table = b.look("CoffeeTable", dims=(round(float(b.rng.uniform(0.9, 1.2)), 2), None, None))
        ct = Frame(*fr.point(0, sofa_d / 2 + 0.5 + table.dims[1] / 2), fr.facing)
        ct_parts = target_parts("CoffeeTable", ct, 0.0, True, table)[0]
        r, top = footprint(ct_parts)
        if _chance(b, 0.85) and b.fits(r, top, g) and b.affords(ct_parts):
            c = b.add(b.instance("CoffeeTable", table, ct_parts, 0, note="in front of Sofa"),
                      group=g)
            b.top_surface(c, ct_parts[0], inset=0.04)
            rug = furniture_parts("Rug", Frame(*fr.point(0, 1.2), fr.facing),
                                  (sofa_w + 0.4, 1.6, 0.01))
            if _chance(b, 0.6) and b.affords(rug):
                b._add_no_footprint(Obj("Rug", -1, rug, note="under CoffeeTable"))
        for lx in (-1, 1):
            if _chance(b, 0.6):
                side = b.look("SideTable")
                st = Frame(*fr.point(lx * (sofa_w / 2 + 0.3), -sofa_d / 2 + side.dims[1] / 2),
                           fr.facing)
                st_parts = target_parts("SideTable", st, 0.0, True, side)[0]
                r, top = footprint(st_parts)
                if b.fits(r, top, g) and b.affords(st_parts):
                    i = b.add(b.instance("SideTable", side, st_parts, 0, note="beside Sofa"),
                              group=g)
                    b.top_surface(i, st_parts[0], inset=0.03)
                    if _chance(b, 0.5):
                        b.place_on_surface("DeskLamp", surfaces=[i])
    # TV stand opposite the sofa
    tv_sides = [_opposite(sofa_side)] if sofa_side is not None else None
    tv = _plain(b, "TVStand", sides=tv_sides, dims=(round(float(b.rng.uniform(1.2, 1.6)), 2),
                                                   0.45, 0.5))
    if tv is None:
        tv = _plain(b, "TVStand")
    if tv is not None:
        idx, fr, side, u = tv
        if _chance(b, 0.7):
            b.place_on_surface("Television", surfaces=[idx])
        else:
            b.wall_target("Television", sides=[side], u=u, z=1.4,
                          look=b.look("Television", variants=("slim", "bezel")))
    b.add_door()
    for _ in range(_count(b, 1, 2)):
        if _chance(b, 0.5):
            b.place_target_floor_wall("ArmChair")
        else:
            b.place_target_free("ArmChair")
    if _chance(b, 0.6):
        b.place_target_floor_wall("FloorLamp", corner=True)
    for name, p in (("ShelvingUnit", 0.5), ("Dresser", 0.25), ("Plant", 0.5),
                    ("GarbageCan", 0.3)):
        if _chance(b, p):
            _corner_plant(b) if name == "Plant" else _plain(b, name)
    if _chance(b, 0.35):
        d = _plain(b, "Desk")
        if d is not None:
            _chair_at(b, d)
    if max(b.width, b.depth) >= 6.5 and _chance(b, 0.35):
        _dining_set(b, _count(b, 2, 4))
    if _chance(b, 0.4):
        i = b.place_target_floor_wall("SideTable")
        if i is not None:
            b.top_surface(i[0], b.objects[i[0]].parts[0], inset=0.03)
    _windows(b, 1, 2)
    for _ in range(_count(b, 0, 2)):
        b.wall_target("Poster")
    _shelves(b, 1, 2)
    n = {"RemoteControl": _count(b, 1, 2), "Newspaper": _count(b, 0, 2),
         "Laptop": int(_chance(b, 0.5)), "TissueBox": int(_chance(b, 0.5)),
         "Box": _count(b, 0, 1), "Cup": int(_chance(b, 0.3)),
         "AlarmClock": int(_chance(b, 0.1)), "DeskLamp": int(_chance(b, 0.3))}
    for name, k in n.items():
        for _ in range(k):
            b.place_on_surface(name)
    for _ in range(_count(b, 0, 1)):
        b.place_target_floor_wall("Box")


def _front_strip(fr: Frame, seat: Part, back_depth: float, arms: float):
    """The seat area of a sofa in front of its back cushion and between its arms (``arms``
    wide), as a world rectangle."""
    lo, hi = seat.lo, seat.hi
    f = fr.forward
    x0, y0, x1, y1 = lo[0] + 0.05, lo[1] + 0.05, hi[0] - 0.05, hi[1] - 0.05
    if f[0] == 0.0:
        x0, x1 = x0 + arms, x1 - arms
    else:
        y0, y1 = y0 + arms, y1 - arms
    if f == (0.0, 1.0):
        y0 += back_depth
    elif f == (0.0, -1.0):
        y1 -= back_depth
    elif f == (1.0, 0.0):
        x0 += back_depth
    else:
        x1 -= back_depth
    return (x0, y0, x1, y1)


def _opposite(side: int) -> int:
    return {0: 1, 1: 0, 2: 3, 3: 2}[side]


def _chair_at(b: RoomBuilder, placed):
    """A chair in front of a desk (same group, facing the desk)."""
    idx, fr, side, u = placed
    desk = b.objects[idx].parts[0]
    depth = 2 * (desk.half[1] if side < 2 else desk.half[0])
    chair = b.look("Chair")
    cd = chair.dims[1]
    c = Frame(*fr.point(0, depth / 2 + cd / 2 - 0.1), _opposite_facing(fr.facing))
    parts = target_parts("Chair", c, 0.0, True, chair)[0]
    g = b.footprints[-1].group
    r, top = footprint(parts)
    if b.fits(r, top, g) and b.affords(parts):
        b.add(b.instance("Chair", chair, parts, 0, note="at Desk"), group=g)


def _opposite_facing(f: int) -> int:
    return {0: 1, 1: 0, 2: 3, 3: 2}[f]


def _bedroom(b: RoomBuilder):
    g = b.new_group()
    bed = b.look("Bed", dims=(float(b.rng.choice([1.0, 1.4, 1.6])), None, None))
    bed_w, bed_d, _h = bed.dims
    got = b.try_against_wall(lambda fr: target_parts("Bed", fr, 0.0, True, bed)[0],
                             bed_w + 1.0, bed_d, group=g)
    if got is not None:
        fr, parts, side, u = got
        parts, main = target_parts("Bed", fr, 0.0, True, bed)
        look = bed
        bed = b.add(b.instance("Bed", look, parts, main, note="against wall"), group=g)
        duvet = parts[main]
        b.add_surface(bed, (duvet.lo[0] + 0.1, duvet.lo[1] + 0.1, duvet.hi[0] - 0.1,
                            duvet.hi[1] - 0.1), duvet.hi[2])
        stands = []
        for lx in (-1, 1):
            if _chance(b, 0.75):
                spec = FURNITURE["Nightstand"]
                ns = Frame(*fr.point(lx * (bed_w / 2 + 0.03 + spec.dims[0] / 2),
                                     -bed_d / 2 + spec.dims[1] / 2), fr.facing)
                p = furniture_parts("Nightstand", ns)
                r, top = footprint(p)
                if b.fits(r, top, g) and b.affords(p):
                    i = b.add(Obj("Nightstand", -1, p, note="beside Bed"), group=g)
                    b.top_surface(i, p[0], inset=0.03)
                    stands.append(i)
        if stands:
            if _chance(b, 0.85):
                b.place_on_surface("AlarmClock", surfaces=stands)
            if _chance(b, 0.6):
                b.place_on_surface("DeskLamp", surfaces=stands)
    if _chance(b, 0.8):
        d = _plain(b, "Dresser")
        if d is not None and _chance(b, 0.3):
            b.place_on_surface("Television", surfaces=[d[0]])
    if _chance(b, 0.5):
        d = _plain(b, "Desk")
        if d is not None:
            _chair_at(b, d)
            if _chance(b, 0.7):
                b.place_on_surface("Laptop", surfaces=[d[0]])
    b.add_door()
    if _chance(b, 0.45):
        _plain(b, "Wardrobe")
    if _chance(b, 0.45):
        i = b.place_target_floor_wall("SideTable")
        if i is not None:
            b.top_surface(i[0], b.objects[i[0]].parts[0], inset=0.03)
    if _chance(b, 0.3):
        b.place_target_floor_wall("ArmChair")
    if _chance(b, 0.4):
        b.place_target_floor_wall("FloorLamp", corner=True)
    for name, p in (("ShelvingUnit", 0.3), ("Plant", 0.3), ("GarbageCan", 0.4)):
        if _chance(b, p):
            _corner_plant(b) if name == "Plant" else _plain(b, name)
    if _chance(b, 0.2):
        b.place_target_free("Chair")
    for _ in range(_count(b, 1, 2)):
        b.wall_target("Poster")
    _windows(b, 1, 2)
    _shelves(b, 1, 2)
    n = {"Laptop": int(_chance(b, 0.35)), "RemoteControl": int(_chance(b, 0.3)),
         "Newspaper": int(_chance(b, 0.2)), "TissueBox": int(_chance(b, 0.4)),
         "Box": _count(b, 0, 1), "AlarmClock": int(_chance(b, 0.2))}
    for name, k in n.items():
        for _ in range(k):
            b.place_on_surface(name)
    for _ in range(_count(b, 0, 1)):
        b.place_target_floor_wall("Box")


def _bathroom(b: RoomBuilder):
    # bathtub in a corner, along a wall long enough for it
    sides = [s for s in range(4) if b.wall_length(s) >= 2.4]
    tub_w = 1.6 if sides else 1.4
    sides = sides or list(range(4))
    got = b.try_against_wall(lambda fr: furniture_parts("Bathtub", fr, (tub_w, 0.75, 0.55)),
                             tub_w, 0.75, sides, corner=True)
    if got is not None:
        fr, parts, side, u = got
        tub = b.add(Obj("Bathtub", -1, parts, note="in a corner"))
        name = "ShowerCurtain" if _chance(b, 0.5) else "ShowerDoor"
        look = b.look(name, dims=(tub_w - 0.04, None, None))
        cf = Frame(*fr.point(0, 0.75 / 2 - 0.06), fr.facing)
        cparts, main = target_parts(name, cf, 0.55, False, look)
        if b.affords(cparts):
            b._add_no_footprint(b.instance(name, look, cparts, main, parent=tub,
                                           note="along Bathtub"))
    # toilet with paper hanger and plunger
    spec = FURNITURE["Toilet"]
    got = b.try_against_wall(lambda fr: furniture_parts("Toilet", fr), 0.9, spec.dims[1],
                             clearance=0.6)
    if got is not None:
        fr, parts, side, u = got
        t = b.add(Obj("Toilet", -1, parts, note="against wall"))
        b.top_surface(t, parts[1], inset=0.02)
        sgn = 1 if _chance(b, 0.5) else -1
        hanger = b.look("ToiletPaperHanger")
        hang = b.wall_target("ToiletPaperHanger", sides=[side], u=round(u + sgn * 0.42, 3),
                             look=hanger)
        if hang is not None:
            h_idx = hang[0]
            roll = b.look("ToiletPaper", variants=("roll", "tail", "soft"))
            _w, rd, rh = roll.dims
            rf = b.wall_frame(side, hang[2], 0.0)
            rf = Frame(*rf.point(0, hanger.dims[1] + rd / 2 - 0.03), rf.facing)
            z0 = TARGETS["ToiletPaper"].mount_height + rd / 2 - rh
            rparts, rmain = target_parts("ToiletPaper", rf, z0, False, roll)
            if b.affords(rparts):
                b._add_no_footprint(b.instance("ToiletPaper", roll, rparts, rmain, parent=h_idx,
                                               note="on ToiletPaperHanger"))
        if _chance(b, 0.8):
            pf = b.wall_frame(side, u - sgn * 0.38, 0.0)
            pf = Frame(*pf.point(0, 0.12), pf.facing)
            plunger = b.look("Plunger")
            pparts, pmain = target_parts("Plunger", pf, 0.0, False, plunger)
            if b.affords(pparts):
                b._add_no_footprint(b.instance("Plunger", plunger, pparts, pmain,
                                               note="beside Toilet"))
    # vanity with mirror and hand towel
    got = _plain(b, "Vanity", clearance=0.6) or _plain(b, "Vanity", dims=(0.6, 0.45, 0.85),
                                                       clearance=0.5)
    if got is not None:
        idx, fr, side, u = got
        b.wall_furniture("Mirror", 1.55, sides=[side], u=u)
        if _chance(b, 0.85):
            sgn = 1 if _chance(b, 0.5) else -1
            if not _towel_on_holder(b, "HandTowelHolder", "HandTowel", side, u + sgn * 0.7):
                _towel_on_holder(b, "HandTowelHolder", "HandTowel", side, u - sgn * 0.7)
    b.add_door()
    for _ in range(_count(b, 1, 2)):
        _towel_on_holder(b, "TowelHolder", "Towel", None, None)
    if _chance(b, 0.5):
        _windows(b, 1, 1)
    if _chance(b, 0.5):
        _plain(b, "GarbageCan", clearance=0.6)
    if _chance(b, 0.3):
        _plain(b, "ShelvingUnit", dims=(0.6, 0.35, 1.0), clearance=0.6)
    _shelves(b, 1, 2)
    n = {"TissueBox": int(_chance(b, 0.5)), "Box": int(_chance(b, 0.2))}
    for name, k in n.items():
        for _ in range(k):
            b.place_on_surface(name)
    if _chance(b, 0.3):
        b.place_on_surface("ToiletPaper",
                           look=b.look("ToiletPaper", variants=("standing", "soft")))


def _towel_on_holder(b: RoomBuilder, holder: str, towel: str, side, u):
    hl, tl = b.look(holder), b.look(towel)
    (hw, hd, hh), (_tw, td, th) = hl.dims, tl.dims
    zc = TARGETS[holder].mount_height
    got = b.place_on_wall(holder, (zc + (zc - th - 0.05)) / 2 + 0.015, hw, th + 0.1, hd,
                          lambda fr: target_parts(holder, fr, zc - hh / 2, False, hl),
                          category=CATEGORY_ID[holder],
                          sides=None if side is None else [side], u=None if u is None else
                          round(u, 3), variant=hl.variant)
    if got is None:
        return False
    h_idx, side, uu = got
    fr = b.wall_frame(side, uu, 0.0)
    tf = Frame(*fr.point(0, hd + td / 2), fr.facing)
    tparts, tmain = target_parts(towel, tf, zc - hh / 2 - 0.02 - th, False, tl)
    if b.affords(tparts):
        b._add_no_footprint(b.instance(towel, tl, tparts, tmain, parent=h_idx,
                                       note=f"on {holder}"))
    return True


#: Clutter instances a room type is filled with: (least, most) drawn per room. The least is
#: above ``MIN_CLUTTER`` so that a room keeps enough after the generator prunes targets.
CLUTTER_RANGE = {"kitchen": (23, 28), "living_room": (23, 28), "bedroom": (15, 18),
                 "bathroom": (12, 14)}
#: What every room of a type holds at least (iTHOR's rooms are about as full).
MIN_CLUTTER = {"kitchen": 20, "living_room": 20, "bedroom": 12, "bathroom": 10}


def room_clutter(room_type: str) -> tuple[str, ...]:
    """The clutter kinds of a room type (catalog order)."""
    return tuple(n for n, spec in CLUTTER.items() if room_type in spec.rooms)


def _clutter(b: RoomBuilder):
    """Fill surfaces and floor with clutter: large kinds stand solid against walls, small
    ones lie loose on the floor or stand on tops. The first ``MIN_CLUTTER`` stand on
    furniture or the floor, so that removing a target later never takes them with it."""
    kinds = room_clutter(b.room_type)
    want = _count(b, *CLUTTER_RANGE[b.room_type])
    furniture = [s.owner for s in b.surfaces if b.objects[s.owner].category < 0]
    placed = _place_clutter(b, kinds, MIN_CLUTTER[b.room_type], furniture)
    _place_clutter(b, kinds, want - placed, None)


def _place_clutter(b: RoomBuilder, kinds, n: int, surfaces, tries_per_item: int = 6) -> int:
    """Place up to ``n`` clutter instances of random ``kinds`` (tops of ``surfaces`` owners,
    default any); returns how many were placed."""
    placed = 0
    for _ in range(max(n, 0) * tries_per_item):
        if placed >= n:
            break
        name = kinds[int(b.rng.integers(len(kinds)))]
        spec = CLUTTER[name]
        where = spec.placement[int(b.rng.integers(len(spec.placement)))]
        if where == SURFACE:
            got = b.place_on_surface(name, surfaces=surfaces)
        elif spec.blocks:
            got = b.place_floor_wall(name, clearance=0.5)
        else:
            got = b.place_loose(name)
        placed += got is not None
    return placed


def _shelves(b: RoomBuilder, lo: int, hi: int):
    """Shelves on free wall spans, between waist and eye height, each a surface (placed
    after the wall targets, before the small ones)."""
    for _ in range(_count(b, lo, hi)):
        w = round(float(b.rng.uniform(0.6, 1.0)), 2)
        d = FURNITURE["WallShelf"].dims[1]
        got = b.wall_furniture("WallShelf", round(float(b.rng.uniform(1.0, 1.45)), 2),
                               dims=(w, d, 0.03))
        if got is not None:
            b.top_surface(got[0], b.objects[got[0]].parts[0], inset=0.02)


def _filled(plan):
    """A plan followed by its room's clutter."""
    def fill(b: RoomBuilder):
        plan(b)
        _clutter(b)
    return fill


PLANS = {rt: _filled(plan) for rt, plan in (("kitchen", _kitchen), ("living_room", _living_room),
                                            ("bedroom", _bedroom), ("bathroom", _bathroom))}
