"""What a room can contain: the 38 Ges-THOR target categories and the non-target furniture.

Sizes are full dimensions in metres in an object's own frame (x: width along the wall it
backs onto, y: depth away from that wall, z: height). Every object is built from boxes,
spheres, capsules and ellipsoids only (MJX ray casts miss cylinders). Targets and clutter
come in shape variants, each instance with its own size and colours drawn from palettes
shared between categories (``draw_colour``), so that shape and context name a category.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The 38 Ges-THOR target types; a category id is an index into this tuple.
CATEGORIES: tuple[str, ...] = (
    "AlarmClock", "Apple", "ArmChair", "Bed", "Box", "Bread", "ButterKnife", "Chair",
    "CoffeeTable", "Cup", "DeskLamp", "DiningTable", "FloorLamp", "Fork", "HandTowel",
    "HandTowelHolder", "Knife", "Laptop", "Newspaper", "PaperTowelRoll", "Plate", "Plunger",
    "Poster", "Potato", "RemoteControl", "ShowerCurtain", "ShowerDoor", "SideTable", "Sofa",
    "Spoon", "Television", "TissueBox", "ToiletPaper", "ToiletPaperHanger", "Tomato", "Towel",
    "TowelHolder", "Window",
)
CATEGORY_ID: dict[str, int] = {name: i for i, name in enumerate(CATEGORIES)}

ROOM_TYPES: tuple[str, ...] = ("kitchen", "living_room", "bedroom", "bathroom")
SPLITS: tuple[str, ...] = ("train", "val", "test")
#: Scene numbers (1-based, per room type) of each split.
SPLIT_SCENES: dict[str, range] = {"train": range(1, 21), "val": range(21, 26), "test": range(26, 31)}
SCENES_PER_ROOM = 30

CELL_SIZE = 0.25
AGENT_RADIUS = 0.2
AGENT_HEIGHT = 1.8          # top of the agent capsule
CAMERA_HEIGHT = 1.5
SUCCESS_DISTANCE = 1.5
WALL_HEIGHT = 2.6
WALL_THICKNESS = 0.1
UNREACHABLE = 1e6

#: Footprint side ranges (min, max) in metres per room type, like iTHOR's rooms.
ROOM_SIDES: dict[str, tuple[float, float]] = {
    "kitchen": (4.0, 6.0),
    "living_room": (5.0, 8.0),
    "bedroom": (4.0, 6.0),
    "bathroom": (2.5, 4.0),
}

SURFACE, FLOOR, WALL = "surface", "floor", "wall"

#: Named colour palettes (RGB in [0, 1]) shared between categories, so that a colour never
#: names a category: every category draws from several of them, and each is drawn by many.
PALETTES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "wood": ((0.76, 0.60, 0.42), (0.45, 0.30, 0.18), (0.55, 0.27, 0.17), (0.85, 0.70, 0.50),
             (0.30, 0.20, 0.13), (0.62, 0.44, 0.27)),
    "whites": ((0.96, 0.96, 0.95), (0.93, 0.91, 0.86), (0.98, 0.97, 0.92), (0.89, 0.91, 0.93)),
    "greys": ((0.75, 0.75, 0.75), (0.55, 0.56, 0.58), (0.40, 0.40, 0.42), (0.65, 0.63, 0.60)),
    "blacks": ((0.08, 0.08, 0.09), (0.15, 0.15, 0.16), (0.23, 0.22, 0.21)),
    "metals": ((0.62, 0.63, 0.66), (0.80, 0.81, 0.83), (0.72, 0.60, 0.30), (0.72, 0.45, 0.30),
               (0.42, 0.43, 0.46)),
    "reds": ((0.80, 0.10, 0.10), (0.65, 0.12, 0.15), (0.90, 0.30, 0.22), (0.52, 0.08, 0.12)),
    "oranges": ((0.95, 0.55, 0.15), (0.85, 0.42, 0.18), (0.92, 0.65, 0.35)),
    "yellows": ((0.95, 0.85, 0.30), (0.88, 0.72, 0.20), (0.98, 0.92, 0.58)),
    "greens": ((0.20, 0.55, 0.25), (0.45, 0.70, 0.25), (0.15, 0.35, 0.20), (0.58, 0.74, 0.45)),
    "blues": ((0.15, 0.35, 0.70), (0.25, 0.55, 0.85), (0.10, 0.20, 0.40), (0.45, 0.65, 0.80)),
    "pastels": ((0.95, 0.75, 0.80), (0.70, 0.90, 0.80), (0.78, 0.72, 0.90), (0.98, 0.80, 0.65),
                (0.72, 0.85, 0.95)),
    "browns": ((0.62, 0.47, 0.28), (0.70, 0.52, 0.30), (0.48, 0.33, 0.20), (0.78, 0.60, 0.38)),
    "beiges": ((0.85, 0.78, 0.65), (0.80, 0.71, 0.57), (0.91, 0.86, 0.76)),
    "glass": ((0.70, 0.82, 0.90), (0.60, 0.74, 0.84), (0.80, 0.88, 0.92), (0.66, 0.78, 0.76)),
}

_FOOD_RED = ("reds", "greens", "yellows", "oranges")
_TABLEWARE = ("whites", "pastels", "blues", "greys", "reds", "greens", "yellows", "blacks")
_CUTLERY = ("metals", "greys", "blacks", "whites", "wood")
_FURNISH = ("wood", "whites", "greys", "blacks")
_FABRIC = ("reds", "blues", "greens", "greys", "beiges", "browns", "pastels", "yellows",
           "blacks", "whites")
_PLASTIC = ("whites", "reds", "blues", "greens", "yellows", "pastels", "blacks", "greys")
_PAPER = ("whites", "beiges", "pastels", "greys", "yellows", "blues", "reds")
_ELECTRONIC = ("blacks", "greys", "metals", "whites")
_FIXTURE = ("metals", "whites", "blacks", "wood", "greys")


@dataclass(frozen=True)
class ObjectSpec:
    """A kind of object (a target category or a clutter kind): its shape variants, each a
    template of ``parts.TEMPLATES`` with nominal full dims (w along the wall it backs onto,
    d away from it, h up), the per-instance size jitter (a fraction of each dim), the
    palettes its main colour and its accent colour (legs, frames, handles) are drawn from,
    where it goes and in which rooms."""

    name: str
    variants: dict[str, tuple[str, tuple[float, float, float]]]
    palettes: tuple[str, ...]
    accents: tuple[str, ...]
    placement: tuple[str, ...]      # SURFACE, FLOOR and/or WALL
    rooms: tuple[str, ...]
    mount_height: float = 0.0       # centre height for WALL placement
    jitter: float = 0.12
    blocks: bool = False            # a floor instance is solid (clutter: the large ones)

    @property
    def dims(self) -> tuple[float, float, float]:
        """Nominal dims of the first variant."""
        return next(iter(self.variants.values()))[1]


def _o(name, variants, palettes, accents, placement, rooms, mount_height=0.0, jitter=0.12,
       blocks=False):
    return ObjectSpec(name, {k: (t, tuple(d)) for k, (t, d) in variants.items()},
                      tuple(palettes), tuple(accents), tuple(placement), tuple(rooms),
                      mount_height, jitter, blocks)


_K, _L, _B, _T = "kitchen", "living_room", "bedroom", "bathroom"
_ALL = (_K, _L, _B, _T)

TARGETS: dict[str, ObjectSpec] = {s.name: s for s in (
    _o("AlarmClock",
       {"cube": ("block", (0.13, 0.07, 0.10)), "round": ("oval", (0.12, 0.06, 0.12)),
        "bells": ("bells", (0.12, 0.06, 0.14))},
       ("reds", "blacks", "whites", "blues", "metals", "pastels"), ("metals", "blacks"), [SURFACE],
       [_B, _L], jitter=0.15),
    _o("Apple",
       {"round": ("ball", (0.085, 0.085, 0.085)), "tall": ("oval", (0.08, 0.08, 0.095)),
        "stem": ("stem_ball", (0.085, 0.085, 0.11))},
       _FOOD_RED, ("browns", "greens"), [SURFACE], [_K]),
    _o("ArmChair",
       {"club": ("box_arms", (0.85, 0.85, 0.90)), "round_arms": ("round_arms", (0.90, 0.85, 0.85)),
        "tub": ("tub", (0.80, 0.80, 0.80))},
       _FABRIC, _FURNISH, [FLOOR], [_L, _B], jitter=0.08),
    _o("Bed",
       {"plain": ("bed", (1.50, 2.05, 1.05)), "twin_pillows": ("bed_pillows", (1.50, 2.05, 1.00)),
        "footboard": ("bed_footboard", (1.50, 2.10, 1.10))},
       ("whites", "blues", "greys", "pastels", "beiges", "reds", "greens"), _FURNISH, [FLOOR],
       [_B], jitter=0.05),
    _o("Box",
       {"carton": ("block", (0.40, 0.30, 0.30)), "lidded": ("lidded", (0.36, 0.28, 0.26)),
        "flaps": ("flaps", (0.42, 0.32, 0.32))},
       ("browns", "beiges", "whites", "reds", "blues", "greens", "greys"), ("browns", "whites"),
       [FLOOR, SURFACE], _ALL, jitter=0.2),
    _o("Bread",
       {"loaf": ("oval", (0.28, 0.14, 0.12)), "baguette": ("lying", (0.50, 0.07, 0.07)),
        "sandwich": ("loaf_box", (0.22, 0.12, 0.13))},
       ("browns", "beiges", "yellows", "oranges", "whites"), ("browns", "beiges"), [SURFACE],
       [_K]),
    _o("ButterKnife",
       {"flat": ("block", (0.20, 0.025, 0.012)), "handled": ("blade_handle", (0.21, 0.024, 0.016)),
        "rounded": ("blade_caphandle", (0.20, 0.024, 0.018))},
       _CUTLERY, _CUTLERY, [SURFACE], [_K], jitter=0.1),
    _o("Chair",
       {"four_leg": ("chair_legs", (0.46, 0.46, 0.92)),
        "panel": ("chair_panels", (0.46, 0.48, 0.88)),
        "pedestal": ("chair_pedestal", (0.48, 0.48, 0.90)),
        "upholstered": ("chair_block", (0.50, 0.50, 0.95))},
       ("wood", "whites", "blacks", "greys", "reds", "blues", "greens", "beiges"),
       _FURNISH + ("metals",), [FLOOR], [_K, _L, _B], jitter=0.06),
    _o("CoffeeTable",
       {"legs": ("table_legs", (1.00, 0.55, 0.42)), "slab": ("block", (1.00, 0.55, 0.40)),
        "trestle": ("table_trestle", (1.05, 0.55, 0.44)),
        "pedestal": ("table_pedestal", (0.80, 0.60, 0.42))},
       _FURNISH, _FURNISH + ("metals",), [FLOOR], [_L], jitter=0.1),
    _o("Cup",
       {"mug": ("mug", (0.11, 0.08, 0.11)), "tumbler": ("upright", (0.07, 0.07, 0.12)),
        "teacup": ("teacup", (0.12, 0.09, 0.07))},
       _TABLEWARE, _TABLEWARE, [SURFACE], [_K, _L]),
    _o("DeskLamp",
       {"shade": ("lamp_shade", (0.22, 0.22, 0.45)), "globe": ("lamp_globe", (0.18, 0.18, 0.40)),
        "bowl": ("lamp_bowl", (0.24, 0.24, 0.42))},
       ("whites", "beiges", "yellows", "pastels", "greens", "blacks", "reds"),
       ("metals", "blacks", "wood", "whites"), [SURFACE], [_L, _B]),
    _o("DiningTable",
       {"legs": ("table_legs", (1.40, 0.90, 0.75)),
        "trestle": ("table_trestle", (1.40, 0.90, 0.75)),
        "pedestal": ("table_pedestal", (1.20, 0.90, 0.75))},
       _FURNISH, _FURNISH + ("metals",), [FLOOR], [_K, _L], jitter=0.03),
    _o("FloorLamp",
       {"shade": ("lamp_shade", (0.34, 0.34, 1.70)), "globe": ("lamp_globe", (0.32, 0.32, 1.60)),
        "bowl": ("lamp_bowl", (0.40, 0.40, 1.75))},
       ("whites", "beiges", "yellows", "pastels", "greens", "blacks", "reds"),
       ("metals", "blacks", "wood", "whites"), [FLOOR], [_L, _B], jitter=0.08),
    _o("Fork",
       {"flat": ("block", (0.18, 0.025, 0.012)),
        "handled": ("blade_caphandle", (0.19, 0.026, 0.016)),
        "tines": ("tines", (0.19, 0.028, 0.012))},
       _CUTLERY, _CUTLERY, [SURFACE], [_K], jitter=0.1),
    _o("HandTowel",
       {"flat": ("block", (0.30, 0.02, 0.40)), "folded": ("draped", (0.30, 0.03, 0.38)),
        "bunched": ("oval", (0.30, 0.06, 0.36))},
       _FABRIC, _FABRIC, [WALL], [_T], mount_height=0.95, jitter=0.1),
    _o("HandTowelHolder",
       {"bar": ("block", (0.36, 0.05, 0.03)), "posts": ("bar_posts", (0.36, 0.06, 0.04)),
        "rod": ("rod", (0.36, 0.05, 0.035))},
       _FIXTURE, _FIXTURE, [WALL], [_T], mount_height=1.17, jitter=0.08),
    _o("Knife",
       {"flat": ("block", (0.26, 0.03, 0.015)), "handled": ("blade_handle", (0.27, 0.032, 0.02)),
        "chef": ("blade_caphandle", (0.30, 0.045, 0.022))},
       _CUTLERY, _CUTLERY, [SURFACE], [_K], jitter=0.1),
    _o("Laptop",
       {"open": ("laptop_open", (0.34, 0.24, 0.24)), "closed": ("block", (0.34, 0.24, 0.022)),
        "keys": ("laptop_keys", (0.36, 0.25, 0.25))},
       _ELECTRONIC + ("blues", "reds"), ("blacks", "greys"), [SURFACE], [_K, _L, _B], jitter=0.1),
    _o("Newspaper",
       {"flat": ("block", (0.30, 0.22, 0.015)), "folded": ("stacked", (0.30, 0.22, 0.03)),
        "rolled": ("lying", (0.32, 0.06, 0.06))},
       _PAPER, _PAPER, [SURFACE], [_L, _B], jitter=0.1),
    _o("PaperTowelRoll",
       {"roll": ("upright", (0.11, 0.11, 0.28)), "stand": ("on_stand", (0.13, 0.13, 0.32)),
        "lying": ("lying", (0.28, 0.11, 0.11))},
       ("whites", "beiges", "pastels", "yellows", "blues"), _FIXTURE, [SURFACE], [_K],
       jitter=0.08),
    _o("Plate",
       {"round": ("oval", (0.24, 0.24, 0.025)), "square": ("block", (0.22, 0.22, 0.02)),
        "stack": ("stack2", (0.24, 0.24, 0.05))},
       _TABLEWARE, _TABLEWARE, [SURFACE], [_K]),
    _o("Plunger",
       {"cup": ("plunger_cup", (0.14, 0.14, 0.55)),
        "bellows": ("plunger_bellows", (0.15, 0.15, 0.52)),
        "knob": ("plunger_knob", (0.13, 0.13, 0.58))},
       ("reds", "blacks", "yellows", "oranges", "blues", "greys"),
       ("wood", "blacks", "whites", "metals"), [FLOOR], [_T], jitter=0.08),
    _o("Poster",
       {"portrait": ("block", (0.60, 0.02, 0.80)), "landscape": ("block", (0.90, 0.02, 0.60)),
        "framed": ("framed", (0.70, 0.03, 0.90))},
       ("reds", "blues", "greens", "yellows", "oranges", "pastels", "blacks", "whites", "greys"),
       _FURNISH + ("metals",), [WALL], [_L, _B], mount_height=1.55, jitter=0.15),
    _o("Potato",
       {"oval": ("oval", (0.10, 0.07, 0.06)), "lumpy": ("twin_oval", (0.12, 0.07, 0.065)),
        "round": ("ball", (0.075, 0.075, 0.075))},
       ("browns", "beiges", "yellows", "reds", "oranges"), ("browns", "beiges"), [SURFACE], [_K],
       jitter=0.15),
    _o("RemoteControl",
       {"bar": ("block", (0.05, 0.17, 0.02)), "buttons": ("buttons", (0.05, 0.18, 0.025)),
        "rounded": ("lying_y", (0.05, 0.19, 0.035))},
       ("blacks", "greys", "whites", "metals", "blues", "reds"),
       ("reds", "greys", "whites", "blacks"), [SURFACE], [_L, _B], jitter=0.1),
    _o("ShowerCurtain",
       {"straight": ("curtain", (1.50, 0.02, 1.60)), "pleated": ("pleated", (1.50, 0.06, 1.60)),
        "half": ("half_curtain", (1.50, 0.03, 1.55))},
       ("whites", "blues", "pastels", "greens", "greys", "beiges", "yellows"),
       ("metals", "whites"), [WALL], [_T], mount_height=1.35, jitter=0.04),
    _o("ShowerDoor",
       {"panel": ("glass_rail", (1.50, 0.02, 1.80)),
        "sliding": ("glass_sliding", (1.50, 0.05, 1.80)),
        "framed": ("glass_framed", (1.50, 0.03, 1.85))},
       ("glass", "whites", "greys"), ("metals", "blacks", "whites"), [WALL], [_T],
       mount_height=1.45, jitter=0.03),
    _o("SideTable",
       {"block": ("block", (0.50, 0.50, 0.60)), "legs": ("table_legs", (0.50, 0.50, 0.58)),
        "pedestal": ("table_pedestal", (0.50, 0.50, 0.62))},
       _FURNISH + ("pastels", "blues"), _FURNISH + ("metals",), [FLOOR], [_L, _B]),
    _o("Sofa",
       {"club": ("box_arms", (2.00, 0.90, 0.85)), "round_arms": ("round_arms", (2.00, 0.92, 0.85)),
        "armless": ("armless", (1.90, 0.88, 0.80))},
       _FABRIC, _FURNISH, [FLOOR], [_L], jitter=0.08),
    _o("Spoon",
       {"flat": ("block", (0.17, 0.035, 0.012)), "bowl": ("bowl_handle", (0.18, 0.04, 0.02)),
        "round": ("bowl_caphandle", (0.17, 0.045, 0.02))},
       _CUTLERY, _CUTLERY, [SURFACE], [_K], jitter=0.1),
    _o("Television",
       {"slim": ("block", (1.10, 0.06, 0.65)), "bezel": ("bezel", (1.10, 0.07, 0.66)),
        "stand": ("tv_stand", (1.00, 0.25, 0.70))},
       _ELECTRONIC, ("blacks", "greys"), [SURFACE, WALL], [_L, _B], mount_height=1.35,
       jitter=0.15),
    _o("TissueBox",
       {"flat": ("block", (0.24, 0.12, 0.10)), "cube": ("block", (0.13, 0.13, 0.14)),
        "tuft": ("tuft", (0.24, 0.12, 0.14))},
       ("blues", "pastels", "whites", "greens", "yellows", "reds", "beiges"),
       ("whites", "pastels"), [SURFACE], [_L, _B, _T], jitter=0.1),
    _o("ToiletPaper",
       {"roll": ("lying", (0.14, 0.11, 0.11)), "tail": ("paper_tail", (0.14, 0.11, 0.20)),
        "soft": ("oval", (0.13, 0.11, 0.11)), "standing": ("upright", (0.11, 0.11, 0.15))},
       ("whites", "pastels", "beiges"), ("whites", "pastels"), [WALL], [_T], mount_height=0.66,
       jitter=0.06),
    _o("ToiletPaperHanger",
       {"bar": ("block", (0.18, 0.07, 0.04)), "post": ("post_rod", (0.18, 0.08, 0.05)),
        "arm": ("arm_ball", (0.18, 0.08, 0.05))},
       _FIXTURE, _FIXTURE, [WALL], [_T], mount_height=0.76, jitter=0.08),
    _o("Tomato",
       {"round": ("ball", (0.08, 0.08, 0.08)), "flat": ("oval", (0.09, 0.09, 0.065)),
        "vine": ("leaf_ball", (0.08, 0.08, 0.095))},
       _FOOD_RED, ("greens",), [SURFACE], [_K], jitter=0.15),
    _o("Towel",
       {"flat": ("block", (0.50, 0.03, 0.70)), "folded": ("draped", (0.50, 0.04, 0.65)),
        "bunched": ("oval", (0.50, 0.08, 0.60))},
       _FABRIC, _FABRIC, [WALL], [_T], mount_height=0.93, jitter=0.1),
    _o("TowelHolder",
       {"bar": ("block", (0.60, 0.06, 0.03)), "posts": ("bar_posts", (0.62, 0.07, 0.04)),
        "rod": ("rod", (0.60, 0.06, 0.035))},
       _FIXTURE, _FIXTURE, [WALL], [_T], mount_height=1.3, jitter=0.08),
    _o("Window",
       {"sill": ("window_sill", (1.00, 0.03, 1.10)), "cross": ("window_cross", (1.00, 0.03, 1.10)),
        "rails": ("window_rails", (1.20, 0.03, 1.00))},
       ("glass", "greys"), ("whites", "wood", "greys", "blacks"), [WALL], _ALL, mount_height=1.45,
       jitter=0.1),
)}
assert tuple(TARGETS) == tuple(sorted(TARGETS)) and set(TARGETS) == set(CATEGORIES)
#: Target categories whose glass parts are drawn see-through (alpha).
GLASS_ALPHA = {"ShowerDoor": 0.45}

#: Non-target objects that fill surfaces and floors; the ``blocks`` ones are solid when they
#: stand on the floor. Names are distinct from the targets' and the furniture's.
CLUTTER: dict[str, ObjectSpec] = {s.name: s for s in (
    _o("Ball",
       {"ball": ("ball", (0.20, 0.20, 0.20)), "small": ("ball", (0.09, 0.09, 0.09))},
       _FOOD_RED + ("blues", "whites"), ("whites",), [FLOOR, SURFACE], [_L, _B], jitter=0.15),
    _o("Basket",
       {"basket": ("block", (0.40, 0.30, 0.28)), "tall": ("block", (0.38, 0.38, 0.50))},
       ("browns", "beiges", "wood", "whites", "greys"), ("browns",), [FLOOR, SURFACE], _ALL,
       jitter=0.15, blocks=True),
    _o("Book",
       {"lying": ("block", (0.16, 0.24, 0.035)), "upright": ("block", (0.04, 0.16, 0.24)),
        "stack": ("stacked", (0.18, 0.25, 0.08))},
       ("reds", "blues", "greens", "blacks", "whites", "yellows", "browns", "oranges"),
       ("reds", "blues", "greens", "whites", "yellows"), [SURFACE], _ALL, jitter=0.15),
    _o("Bottle",
       {"bottle": ("upright", (0.07, 0.07, 0.28)), "short": ("upright", (0.06, 0.06, 0.18)),
        "capped": ("capped", (0.07, 0.07, 0.30))},
       ("greens", "browns", "glass", "whites", "blues", "reds", "yellows"),
       ("blacks", "metals", "whites"), [SURFACE, FLOOR], _ALL),
    _o("Bowl",
       {"bowl": ("oval", (0.18, 0.18, 0.08)), "deep": ("oval", (0.22, 0.22, 0.12))},
       _TABLEWARE + ("wood",), ("whites",), [SURFACE, FLOOR], [_K, _L], jitter=0.15),
    _o("Candle",
       {"pillar": ("upright", (0.07, 0.07, 0.14)), "taper": ("upright", (0.03, 0.03, 0.22))},
       ("whites", "reds", "beiges", "pastels", "yellows"), ("whites",), [SURFACE], _ALL,
       jitter=0.15),
    _o("Can",
       {"can": ("upright", (0.066, 0.066, 0.12))},
       ("reds", "greens", "blues", "metals", "whites", "yellows"), ("metals",), [SURFACE],
       [_K, _L], jitter=0.1),
    _o("CuttingBoard",
       {"board": ("block", (0.38, 0.26, 0.02))},
       ("wood", "whites", "greens", "blacks"), ("wood",), [SURFACE], [_K], jitter=0.15),
    _o("Fruit",
       {"orange": ("ball", (0.08, 0.08, 0.08)), "lemon": ("oval", (0.09, 0.065, 0.065))},
       _FOOD_RED, ("greens",), [SURFACE], [_K], jitter=0.15),
    _o("Jar",
       {"jar": ("upright", (0.10, 0.10, 0.15)), "lidded": ("capped", (0.09, 0.09, 0.16))},
       ("glass", "whites", "browns", "reds", "greens"), ("metals", "whites", "reds"), [SURFACE],
       [_K, _T], jitter=0.15),
    _o("Magazine",
       {"flat": ("block", (0.21, 0.28, 0.008))},
       _PAPER + ("greens", "oranges"), _PAPER, [SURFACE], [_L, _B, _T], jitter=0.1),
    _o("Mat",
       {"mat": ("block", (0.80, 0.50, 0.012))},
       _FABRIC, _FABRIC, [FLOOR], [_T, _B, _K], jitter=0.15),
    _o("Pan",
       {"pan": ("pan", (0.40, 0.24, 0.05))},
       ("blacks", "metals", "greys", "reds"), ("blacks", "wood"), [SURFACE], [_K]),
    _o("Pillow",
       {"pillow": ("oval", (0.45, 0.16, 0.40)), "cushion": ("block", (0.42, 0.12, 0.42)),
        "bolster": ("lying", (0.50, 0.16, 0.16))},
       _FABRIC, _FABRIC, [SURFACE, FLOOR], [_L, _B]),
    _o("Plant",
       {"potted": ("potted", (0.36, 0.36, 0.80)), "small": ("potted", (0.14, 0.14, 0.28))},
       ("greens",), ("browns", "whites", "greys", "reds", "blacks"), [FLOOR, SURFACE], _ALL,
       jitter=0.15, blocks=True),
    _o("Pot",
       {"pot": ("pot", (0.30, 0.24, 0.16)), "saucepan": ("pan", (0.36, 0.18, 0.10))},
       ("metals", "blacks", "reds", "greys", "blues"), ("blacks", "metals"), [SURFACE], [_K]),
    _o("Shoe",
       {"shoe": ("oval", (0.11, 0.28, 0.10)), "boot": ("block", (0.11, 0.28, 0.20))},
       ("blacks", "browns", "whites", "reds", "blues", "greys"), ("whites",), [FLOOR],
       [_B, _L, _T], jitter=0.1),
    _o("SoapBottle",
       {"pump": ("capped", (0.07, 0.07, 0.19)), "bar": ("block", (0.09, 0.06, 0.03))},
       ("whites", "pastels", "greens", "blues", "yellows", "glass"),
       ("whites", "blacks", "metals"), [SURFACE], [_T, _K]),
    _o("Sponge",
       {"sponge": ("block", (0.10, 0.07, 0.035))},
       ("yellows", "greens", "blues", "pastels", "oranges"), ("greens",), [SURFACE], [_K, _T]),
    _o("StorageBox",
       {"crate": ("block", (0.50, 0.35, 0.30)), "small": ("lidded", (0.25, 0.18, 0.12)),
        "tall": ("block", (0.34, 0.34, 0.55))},
       ("browns", "whites", "greys", "blues", "pastels", "beiges", "greens"), ("whites", "greys"),
       [FLOOR, SURFACE], _ALL, jitter=0.15, blocks=True),
    _o("Vase",
       {"vase": ("upright", (0.12, 0.12, 0.26)), "round": ("oval", (0.16, 0.16, 0.22)),
        "bouquet": ("bouquet", (0.14, 0.14, 0.40))},
       ("whites", "blues", "greens", "reds", "pastels", "glass", "blacks"),
       ("greens", "reds", "yellows"), [SURFACE], _ALL, jitter=0.15),
)}
assert not set(CLUTTER) & set(TARGETS)


def spec_of(name: str) -> ObjectSpec:
    """The spec of a target category or clutter kind."""
    return TARGETS[name] if name in TARGETS else CLUTTER[name]


def draw_colour(palettes: tuple[str, ...], rng) -> tuple[float, float, float]:
    """A colour for one instance: a palette, an entry of it, then a small shade towards black
    or white (which keeps [0, 1] colours inside [0, 1] and leaves bad ones outside)."""
    pal = PALETTES[palettes[int(rng.integers(len(palettes)))]]
    c = pal[int(rng.integers(len(pal)))]
    t = float(rng.uniform(-0.1, 0.1))
    return tuple(round(v * (1 + t) if t < 0 else v + (1 - v) * t, 4) for v in c)


@dataclass(frozen=True)
class FurnitureSpec:
    """Non-target furniture: a solid obstacle, usually a receptacle with a top surface."""

    name: str
    dims: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    rooms: tuple[str, ...]
    surface: bool = True            # small targets may stand on its top


def _f(name, dims, rgb, rooms, surface=True):
    return FurnitureSpec(name, tuple(dims), (*rgb, 1.0), tuple(rooms), surface)


FURNITURE: dict[str, FurnitureSpec] = {s.name: s for s in (
    _f("CounterTop", (1.20, 0.62, 0.90), (0.88, 0.86, 0.80), [_K]),
    _f("KitchenIsland", (1.60, 0.90, 0.90), (0.82, 0.80, 0.74), [_K]),
    _f("Cabinet", (1.20, 0.35, 0.70), (0.70, 0.55, 0.38), [_K], surface=False),
    _f("Fridge", (0.80, 0.72, 1.85), (0.85, 0.87, 0.88), [_K], surface=False),
    _f("Stove", (0.60, 0.58, 0.02), (0.12, 0.12, 0.12), [_K], surface=False),
    _f("Sink", (0.55, 0.42, 0.02), (0.55, 0.57, 0.60), [_K, _T], surface=False),
    _f("TVStand", (1.40, 0.45, 0.50), (0.30, 0.22, 0.16), [_L, _B]),
    _f("ShelvingUnit", (1.00, 0.40, 1.00), (0.60, 0.45, 0.30), [_K, _L, _B, _T]),
    _f("Dresser", (1.20, 0.50, 0.85), (0.62, 0.42, 0.26), [_B, _L]),
    _f("Nightstand", (0.45, 0.40, 0.55), (0.58, 0.40, 0.25), [_B]),
    _f("Desk", (1.20, 0.60, 0.75), (0.70, 0.55, 0.38), [_B, _L]),
    _f("Toilet", (0.40, 0.68, 0.42), (0.96, 0.96, 0.96), [_T]),
    _f("ToiletTank", (0.46, 0.20, 0.40), (0.96, 0.96, 0.96), [_T]),
    _f("Bathtub", (1.60, 0.75, 0.55), (0.95, 0.95, 0.97), [_T], surface=False),
    _f("ShowerTray", (0.90, 0.90, 0.12), (0.92, 0.92, 0.94), [_T], surface=False),
    _f("Vanity", (0.80, 0.50, 0.85), (0.50, 0.36, 0.26), [_T]),
    _f("Mirror", (0.70, 0.02, 0.80), (0.78, 0.86, 0.90), [_T], surface=False),
    _f("GarbageCan", (0.32, 0.32, 0.45), (0.30, 0.32, 0.30), _ALL, surface=False),
    _f("Rug", (2.00, 1.40, 0.01), (0.60, 0.30, 0.30), [_L, _B], surface=False),
    _f("Door", (0.90, 0.03, 2.05), (0.52, 0.36, 0.22), _ALL, surface=False),
    _f("Wardrobe", (1.00, 0.60, 2.00), (0.55, 0.38, 0.24), [_B], surface=False),
    _f("Microwave", (0.48, 0.36, 0.28), (0.15, 0.15, 0.16), [_K], surface=False),
    _f("CoffeeMachine", (0.22, 0.28, 0.36), (0.12, 0.12, 0.12), [_K], surface=False),
    _f("Toaster", (0.28, 0.16, 0.18), (0.72, 0.72, 0.74), [_K], surface=False),
    _f("WallShelf", (0.80, 0.20, 0.03), (0.62, 0.46, 0.30), _ALL),
)}

#: Colours of the room shell.
FLOOR_RGBA = {"kitchen": (0.78, 0.74, 0.66, 1.0), "living_room": (0.62, 0.46, 0.32, 1.0),
              "bedroom": (0.66, 0.52, 0.38, 1.0), "bathroom": (0.85, 0.85, 0.88, 1.0)}
WALL_RGBA = {"kitchen": (0.93, 0.92, 0.85, 1.0), "living_room": (0.88, 0.85, 0.78, 1.0),
             "bedroom": (0.80, 0.84, 0.88, 1.0), "bathroom": (0.86, 0.92, 0.92, 1.0)}
CEILING_RGBA = (0.97, 0.97, 0.97, 1.0)


def room_categories(room_type: str) -> tuple[str, ...]:
    """The target categories that may occur in a room type (catalog order)."""
    if room_type not in ROOM_TYPES:
        raise ValueError(f"unknown room type {room_type!r}; expected one of {ROOM_TYPES}")
    return tuple(c for c in CATEGORIES if room_type in TARGETS[c].rooms)
