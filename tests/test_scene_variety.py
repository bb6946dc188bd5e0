"""Scene variety: shape variants, sizes and shared palettes per category, clutter, slot pools,
the colour-classifier bound, every seed building, and bad catalog input named by scene."""

from collections import Counter, defaultdict

import numpy as np
import pytest

from gesjax.scenes.catalog import (CATEGORIES, CATEGORY_ID, CLUTTER, FURNITURE, PALETTES,
                                   ROOM_TYPES, TARGETS)
from gesjax.scenes.errors import SceneBuildError
from gesjax.scenes.layout import Frame
from gesjax.scenes.mjcf import POOLS, assign_slots
from gesjax.scenes.parts import TEMPLATES, draw_look, object_parts
from gesjax.scenes.placement import RoomBuilder
from gesjax.scenes.rooms import MIN_CLUTTER, PLANS
from gesjax.scenes.stats import colour_classifier_accuracy, instance_colour, pool_usage

CAPACITY = {pool: n for pool, _shape, _solid, n in POOLS}


def build(room_type: str, number: int, seed: int = 0):
    """A room as the plans build it (before the generator's pruning), keyed as the generator
    keys it."""
    key = (seed, ROOM_TYPES.index(room_type), number)
    b = RoomBuilder(room_type, np.random.default_rng(list(key)))
    PLANS[room_type](b)
    return b.shell(f"{room_type}_{number:02d}", key)


@pytest.fixture(scope="module")
def rooms():
    return [build(rt, n) for rt in ROOM_TYPES for n in range(1, 31)]


def test_every_category_has_three_shape_variants_from_shared_palettes():
    users = Counter(p for spec in TARGETS.values() for p in set(spec.palettes))
    for spec in TARGETS.values():
        assert len(spec.variants) >= 3, spec.name
        templates = {t for t, _dims in spec.variants.values()}
        assert len(templates) >= 2, spec.name
        assert all(t in TEMPLATES for t in templates), spec.name
        assert len(spec.palettes) >= 2, spec.name
        # every palette a category draws from is drawn by at least one other category
        assert all(users[p] >= 2 for p in spec.palettes), spec.name
    for name, colours in PALETTES.items():
        assert len(colours) >= 3 and all(0 <= v <= 1 for c in colours for v in c), name
    assert not set(CLUTTER) & (set(TARGETS) | set(FURNITURE))


@pytest.mark.parametrize("kind", ["target", "clutter"])
def test_variants_build_primitives_within_their_jittered_dims(kind):
    specs = TARGETS if kind == "target" else CLUTTER
    rng = np.random.default_rng(3)
    for spec in specs.values():
        for variant in spec.variants:
            for _ in range(6):
                look = draw_look(spec, rng, variants=[variant])
                nominal = np.array(spec.variants[variant][1])
                assert (np.abs(np.array(look.dims) / nominal - 1) <= spec.jitter + 1e-3).all()
                parts, main = object_parts(spec, Frame(0.0, 0.0, 2), 0.0, True, look)
                assert 0 <= main < len(parts) and len(parts) <= 7, (spec.name, variant)
                assert sum(p.solid for p in parts) <= 1, (spec.name, variant)
                lo = np.min([p.lo for p in parts], axis=0)
                hi = np.max([p.hi for p in parts], axis=0)
                # facing 2 turns the frame: world x spans the object's depth, y its width
                size = np.array([hi[1] - lo[1], hi[0] - lo[0], hi[2]])
                assert lo[2] >= -1e-4, (spec.name, variant)
                assert (size <= np.array(look.dims) * 1.25 + 0.05).all(), (spec.name, variant,
                                                                            size, look.dims)
                assert (size >= np.array(look.dims) * 0.45 - 0.01).all(), (spec.name, variant,
                                                                           size, look.dims)


def test_nominal_sizes_are_realistic():
    assert max(TARGETS["Apple"].dims) < 0.12 and min(TARGETS["Bed"].dims[:2]) > 1.0
    for spec in TARGETS.values():
        for variant, (_t, dims) in spec.variants.items():
            assert all(0.005 < v <= 2.2 for v in dims), (spec.name, variant)
    for spec in CLUTTER.values():
        for variant, (_t, dims) in spec.variants.items():
            assert all(0.005 < v <= 1.0 for v in dims), (spec.name, variant)


def test_colour_does_not_name_the_category(rooms):
    acc = colour_classifier_accuracy(rooms)
    assert set(acc) == set(ROOM_TYPES)
    for rt, a in acc.items():
        assert a <= 0.35, (rt, a)
    # the classifier is real: one colour per category (v1's catalog) is read perfectly
    rng = np.random.default_rng(0)
    fixed = {c: rng.random(3) for c in range(len(CATEGORIES))}
    kitchens = [build("kitchen", n) for n in range(1, 6)]
    for r in kitchens:
        for o in r.targets:
            o.parts = [type(p)(p.shape, p.center, p.half, (*fixed[o.category], 1.0), p.solid,
                               p.axis) for p in o.parts]
    assert colour_classifier_accuracy(kitchens) == {"kitchen": 1.0}


def test_instances_vary_in_variant_size_and_colour(rooms):
    seen = defaultdict(list)
    for r in rooms:
        for o in r.targets:
            seen[o.name].append(o)
    assert set(seen) == set(CATEGORIES)
    for name, objs in seen.items():
        variants = Counter(o.variant for o in objs)
        assert len(variants) >= min(3, len(objs)) - (len(objs) < 12), (name, variants)
        colours = {tuple(np.round(instance_colour(o), 3)) for o in objs}
        assert len(colours) >= min(len(objs), 5), name
        tops = {round(max(p.hi[2] for p in o.parts) - min(p.lo[2] for p in o.parts), 3)
                for o in objs}
        assert len(tops) >= min(len(objs), 3), name


def test_rooms_are_cluttered_and_fit_the_slot_pools(rooms):
    for r in rooms:
        assert len(r.clutter) >= MIN_CLUTTER[r.room_type], (r.name, len(r.clutter))
        assert all(o.category < 0 and o.name in CLUTTER for o in r.clutter)
        usage = pool_usage(r)
        assert all(usage[k] <= CAPACITY[k] for k in CAPACITY), (r.name, usage)
        assign_slots(r)
    notes = Counter(o.note.split()[0] for r in rooms for o in r.clutter)
    # on furniture tops, loose on the floor, and solid against the walls
    assert notes["on"] > notes["against"] > 20
    floor = [o for r in rooms for o in r.clutter if o.note == "on floor"]
    assert len(floor) > 60 and not any(p.solid for o in floor for p in o.parts)
    solid = [o for r in rooms for o in r.clutter if any(p.solid for p in o.parts)]
    assert solid and all(o.note == "against wall" for o in solid)
    # clutter shares the targets' shapes: spheres beside apples, flat ellipsoids beside plates
    kitchen = [r for r in rooms if r.room_type == "kitchen"]
    assert sum(o.name == "Fruit" for r in kitchen for o in r.clutter) >= 10
    assert sum(o.name == "Bowl" for r in kitchen for o in r.clutter) >= 10


def test_pool_sizes_stay_within_the_kernels_budget():
    assert sum(CAPACITY.values()) <= 200
    assert CAPACITY["solid"] <= 40


def _check_room(r):
    assign_slots(r)
    usage = pool_usage(r)
    assert all(usage[k] <= CAPACITY[k] for k in CAPACITY), (r.name, r.seed, usage)
    assert len(r.clutter) >= MIN_CLUTTER[r.room_type], (r.name, r.seed, len(r.clutter))
    for o in r.objects:
        if o.category >= 0:
            assert o.variant in TARGETS[o.name].variants and o.category == CATEGORY_ID[o.name]
        elif o.clutter:
            assert o.variant in CLUTTER[o.name].variants


@pytest.mark.parametrize("room_type", ROOM_TYPES)
def test_every_new_seed_builds(room_type):
    """25 seeds never used for the committed set, three scene numbers each: the plans fit the
    slot pools and the catalog."""
    for seed in range(1001, 1026):
        for number in (1 + seed % 10, 11 + seed % 10, 21 + seed % 10):
            _check_room(build(room_type, number, seed))


@pytest.mark.slow
@pytest.mark.parametrize("room_type", ROOM_TYPES)
def test_every_new_seed_generates_a_scene_with_the_committed_sets_invariants(room_type):
    """The whole generator (pruning and the run-time success test) for 25 new seeds: every
    target has a reachable success set and an honest start, every start reaches every target,
    and the room fits the slot structure."""
    from gesjax.scenes.generator import generate_scene
    from gesjax.scenes.starts import honest_starts
    for seed in range(1001, 1026):
        room, res = generate_scene(room_type, 1 + seed % 20, seed)
        _check_room(room)
        assert len({o.category for o in room.targets}) >= 4
        assert res.reachable.all() and res.start.sum() >= 10, (room.name, seed)
        assert honest_starts(res.start, res.geodesic).reshape(len(room.targets), -1).any(1).all()
        assert (res.geodesic[:, res.start] < 1e5).all(), (room.name, seed)


def test_seed_7_living_room_29_builds():
    """The room whose pools once overflowed (`scenes build --seed 7`)."""
    _check_room(build("living_room", 29, 7))


def test_generated_rooms_keep_their_invariants_after_pruning():
    from gesjax.scenes.generator import generate_room
    for k, rt in enumerate(ROOM_TYPES):
        r = generate_room(rt, 29, seed=7 + k)
        _check_room(r)
        assert len({o.category for o in r.targets}) >= 4


def test_a_variant_missing_from_the_catalog_names_scene_and_object():
    b = RoomBuilder("kitchen", np.random.default_rng(5))
    PLANS["kitchen"](b)
    k = next(i for i, o in enumerate(b.objects) if o.category >= 0)
    b.objects[k].variant = "hexagonal"
    name = b.objects[k].name
    with pytest.raises(SceneBuildError, match=rf"kitchen_77: object {k} \({name}\).*"
                                              r"variant 'hexagonal' is not in the catalog"):
        b.shell("kitchen_77", (5,))
    c = next(i for i, o in enumerate(b.objects) if o.clutter)
    b.objects[k].variant = next(iter(TARGETS[name].variants))
    b.objects[c].variant = "giant"
    with pytest.raises(SceneBuildError, match=rf"kitchen_77: object {c} \({b.objects[c].name}\)"):
        b.shell("kitchen_77", (5,))


def test_a_palette_colour_outside_0_1_names_scene_and_object(monkeypatch):
    from gesjax.scenes import catalog
    from gesjax.scenes.generator import generate_room
    monkeypatch.setitem(catalog.PALETTES, "whites", ((1.3, 0.8, 0.9),))
    with pytest.raises(SceneBuildError, match=r"bathroom_02: object \d+ \(\w+ \w+, part \d\): "
                                              r"colour \(1\.\d+, .*\) is outside \[0, 1\]"):
        generate_room("bathroom", 2)
    monkeypatch.setitem(catalog.PALETTES, "whites", ((0.7, -0.1, 0.9),))
    with pytest.raises(SceneBuildError, match=r"outside \[0, 1\]"):
        build("kitchen", 4)
