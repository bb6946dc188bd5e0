"""Geometry templates: the parts of every shape variant, furniture piece and counter.

A template is built in an object's local frame (``Frame``) with its footprint centred on the
frame origin, its back at local y = -d/2, its base at height ``z0`` and its top near
``z0 + h``. A template returns its parts and the index of its main (target) geom; part 0 is
the one that bears the object's top surface (a table top, a seat) where it has one. Only a
template's supporting box may be solid, and only when the instance blocks (stands on the
floor), so a composite object has one solid footprint and visual details.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

from .catalog import CLUTTER, FURNITURE, GLASS_ALPHA, TARGETS, ObjectSpec, draw_colour
from .layout import Frame, Part

_WHITE = (0.96, 0.96, 0.96, 1.0)
_DARK = (0.10, 0.10, 0.11, 1.0)
_CAPSULE_MARGIN = 1.15          # half length >= this x radius (Part needs > 1)


def _shade(rgba, k):
    return (min(rgba[0] * k, 1.0), min(rgba[1] * k, 1.0), min(rgba[2] * k, 1.0), rgba[3])


def _tint(rgba, t):
    """Mix a colour towards white by t (keeps [0, 1] colours inside [0, 1])."""
    return tuple(v + (1 - v) * t for v in rgba[:3]) + (rgba[3],)


@dataclass(frozen=True)
class Look:
    """One instance's variant, full dims and colours (RGBA), drawn once before placing it."""

    variant: str
    dims: tuple[float, float, float]
    colour: tuple[float, float, float, float]
    accent: tuple[float, float, float, float]


def draw_look(spec: ObjectSpec, rng, variants=None, dims=None) -> Look:
    """Draw an instance of ``spec``: a variant (of ``variants``, default all), its dims
    jittered by the spec's fraction (``dims`` entries that are not None override), colours
    from its palettes."""
    names = list(spec.variants) if variants is None else list(variants)
    variant = names[int(rng.integers(len(names)))]
    nominal = spec.variants[variant][1] if variant in spec.variants else spec.dims
    j = spec.jitter
    got = tuple(round(v * float(rng.uniform(1 - j, 1 + j)), 4) for v in nominal)
    if dims is not None:
        got = tuple(g if o is None else float(o) for g, o in zip(got, dims))
    alpha = GLASS_ALPHA.get(spec.name, 1.0)
    return Look(variant, got, (*draw_colour(spec.palettes, rng), alpha),
                (*draw_colour(spec.accents, rng), 1.0))


def default_look(spec: ObjectSpec) -> Look:
    """The first variant at nominal dims in each palette's first colour (hand-made scenes)."""
    from .catalog import PALETTES
    variant, (_t, dims) = next(iter(spec.variants.items()))
    return Look(variant, dims, (*PALETTES[spec.palettes[0]][0], GLASS_ALPHA.get(spec.name, 1.0)),
                (*PALETTES[spec.accents[0]][0], 1.0))


# --- primitives in a frame: z_lo..z_hi boxes, centred round shapes ------------------------
def _box(fr, lx, ly, z_lo, z_hi, hx, hy, rgba, solid=False):
    return fr.part("box", lx, ly, (z_lo + z_hi) / 2, hx, hy, (z_hi - z_lo) / 2, rgba, solid)


def _ell(fr, lx, ly, zc, hx, hy, hz, rgba):
    return fr.part("ellipsoid", lx, ly, zc, hx, hy, hz, rgba)


def _sph(fr, lx, ly, zc, r, rgba):
    return fr.part("sphere", lx, ly, zc, r, r, r, rgba)


def _cap(fr, lx, ly, zc, axis, half_len, r, rgba):
    """A capsule along local ``axis`` of half length (end to end) at least 1.15 x radius."""
    half_len = max(half_len, _CAPSULE_MARGIN * r)
    h = {"x": (half_len, r, r), "y": (r, half_len, r), "z": (r, r, half_len)}[axis]
    return fr.part("capsule", lx, ly, zc, *h, rgba, axis=axis)


# --- single primitives ------------------------------------------------------------------
def _block(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + h, w / 2, d / 2, c, solid)], 0


def _ball(fr, z0, w, d, h, c, a, solid):
    r = min(w, d, h) / 2
    return [_sph(fr, 0, 0, z0 + r, r, c)], 0


def _oval(fr, z0, w, d, h, c, a, solid):
    return [_ell(fr, 0, 0, z0 + h / 2, w / 2, d / 2, h / 2, c)], 0


def _upright(fr, z0, w, d, h, c, a, solid):
    r = min(w, d) / 2
    half = max(h / 2, _CAPSULE_MARGIN * r)
    return [_cap(fr, 0, 0, z0 + half, "z", half, r, c)], 0


def _lying(fr, z0, w, d, h, c, a, solid):
    r = min(d, h) / 2
    return [_cap(fr, 0, 0, z0 + r, "x", w / 2, r, c)], 0


def _lying_y(fr, z0, w, d, h, c, a, solid):
    r = min(w, h) / 2
    return [_cap(fr, 0, 0, z0 + r, "y", d / 2, r, c)], 0


# --- small composites ---------------------------------------------------------------------
def _stem_ball(fr, z0, w, d, h, c, a, solid):
    r = min(w, d) / 2
    stem = max(h - 2 * r, 0.02)
    return [_sph(fr, 0, 0, z0 + r, r, c),
            _cap(fr, 0, 0, z0 + 2 * r + stem / 2 - 0.004, "z", stem / 2, 0.005, a)], 0


def _leaf_ball(fr, z0, w, d, h, c, a, solid):
    r = min(w, d) / 2
    return [_sph(fr, 0, 0, z0 + r, r, c),
            _box(fr, 0, 0, z0 + 2 * r - 0.004, z0 + 2 * r + 0.006, 0.3 * w, 0.3 * d, a)], 0


def _twin_oval(fr, z0, w, d, h, c, a, solid):
    return [_ell(fr, -0.18 * w, 0, z0 + h / 2, 0.32 * w, d / 2, h / 2, c),
            _ell(fr, 0.2 * w, 0, z0 + 0.45 * h, 0.3 * w, 0.45 * d, 0.45 * h, _shade(c, 0.95))], 0


def _bells(fr, z0, w, d, h, c, a, solid):
    r = 0.1 * h
    return [_ell(fr, 0, 0, z0 + 0.4 * h, w / 2, d / 2, 0.4 * h, c),
            _sph(fr, -0.3 * w, 0, z0 + 0.8 * h + r, r, a),
            _sph(fr, 0.3 * w, 0, z0 + 0.8 * h + r, r, a)], 0


def _loaf_box(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.6 * h, w / 2, d / 2, c),
            _ell(fr, 0, 0, z0 + 0.6 * h, w / 2, d / 2, 0.4 * h, _shade(c, 0.9))], 0


def _blade_handle(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, -0.2 * w, 0, z0, z0 + 0.5 * h, 0.3 * w, 0.4 * d, c),
            _box(fr, 0.3 * w, 0, z0, z0 + h, 0.2 * w, 0.5 * d, a)], 0


def _blade_caphandle(fr, z0, w, d, h, c, a, solid):
    r = min(d, h) / 2
    return [_box(fr, -0.19 * w, 0, z0, z0 + 0.5 * h, 0.31 * w, 0.45 * d, c),
            _cap(fr, 0.31 * w, 0, z0 + r, "x", 0.19 * w, r, a)], 0


def _tines(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0.25 * w, 0, z0, z0 + h, 0.25 * w, 0.2 * d, c),
            _box(fr, -0.25 * w, -0.3 * d, z0, z0 + 0.7 * h, 0.25 * w, 0.18 * d, c),
            _box(fr, -0.25 * w, 0.3 * d, z0, z0 + 0.7 * h, 0.25 * w, 0.18 * d, c)], 0


def _bowl_handle(fr, z0, w, d, h, c, a, solid):
    return [_ell(fr, -0.32 * w, 0, z0 + h / 2, 0.18 * w, d / 2, h / 2, c),
            _box(fr, 0.18 * w, 0, z0 + 0.2 * h, z0 + 0.5 * h, 0.32 * w, 0.18 * d, c)], 0


def _bowl_caphandle(fr, z0, w, d, h, c, a, solid):
    r = min(0.18 * d, 0.3 * h)
    return [_ell(fr, -0.32 * w, 0, z0 + h / 2, 0.18 * w, d / 2, h / 2, c),
            _cap(fr, 0.18 * w, 0, z0 + 0.4 * h, "x", 0.32 * w, r, a)], 0


def _mug(fr, z0, w, d, h, c, a, solid):
    r = d / 2
    half = max(h / 2, _CAPSULE_MARGIN * r)
    hw = (w - d) / 2
    return [_cap(fr, -hw, 0, z0 + half, "z", half, r, c),
            _box(fr, w / 2 - hw / 2 - 0.002, 0, z0 + 0.5 * half, z0 + 1.5 * half, hw / 2 + 0.004,
                 0.15 * d, c)], 0


def _teacup(fr, z0, w, d, h, c, a, solid):
    hw = (w - d) / 2
    return [_ell(fr, -hw, 0, z0 + h / 2, d / 2, d / 2, h / 2, c),
            _box(fr, w / 2 - hw / 2 - 0.002, 0, z0 + 0.3 * h, z0 + 0.8 * h, hw / 2 + 0.004,
                 0.12 * d, c)], 0


def _laptop_open(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.02, w / 2, d / 2, c),
            _box(fr, 0, -d / 2 + 0.006, z0 + 0.02, z0 + h, w / 2, 0.006, _shade(c, 0.85))], 0


def _laptop_keys(fr, z0, w, d, h, c, a, solid):
    parts, main = _laptop_open(fr, z0, w, d, h, c, a, solid)
    return parts + [_box(fr, 0, 0.1 * d, z0 + 0.02, z0 + 0.024, 0.4 * w, 0.25 * d, a)], main


def _stacked(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + h / 2, w / 2, d / 2, c, solid),
            _box(fr, 0.04 * w, -0.03 * d, z0 + h / 2, z0 + h, 0.42 * w, 0.42 * d, a)], 0


def _draped(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, -d / 4, z0, z0 + h, w / 2, d / 4, c),
            _box(fr, 0, d / 4, z0 + 0.45 * h, z0 + h, 0.48 * w, d / 4, _shade(c, 0.9))], 0


def _on_stand(fr, z0, w, d, h, c, a, solid):
    r = 0.42 * min(w, d)
    base = 0.06 * h
    return [_box(fr, 0, 0, z0, z0 + base, w / 2, d / 2, a),
            _cap(fr, 0, 0, z0 + base + (h - base) / 2, "z", (h - base) / 2, r, c)], 1


def _stack2(fr, z0, w, d, h, c, a, solid):
    return [_ell(fr, 0, 0, z0 + h / 4, w / 2, d / 2, h / 4, c),
            _ell(fr, 0, 0, z0 + 0.75 * h, 0.48 * w, 0.48 * d, h / 4, a)], 0


def _plunger(fr, z0, w, d, h, c, a, solid, cups, knob):
    """A plunger: rubber cups (``cups`` of (scale, height fraction)), a handle, a knob."""
    parts, z = [], z0
    for k, (s, f) in enumerate(cups):
        parts.append(_ell(fr, 0, 0, z + f * h, s * w / 2, s * d / 2, f * h,
                          c if k == 0 else _shade(c, 0.9)))
        z += f * h * 1.6
    top = z0 + (0.93 if knob else 1.0) * h
    parts.append(_cap(fr, 0, 0, (z + top) / 2, "z", (top - z) / 2, 0.013, a))
    if knob:
        parts.append(_sph(fr, 0, 0, top, 0.035 * h, a))
    return parts, 0


def _framed(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + h, w / 2, d / 2, a),
            _box(fr, 0, d / 4 + 0.002, z0 + 0.08 * h, z0 + 0.92 * h, 0.42 * w, d / 4, c)], 1


def _tuft(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.75 * h, w / 2, d / 2, c),
            _ell(fr, 0, 0, z0 + 0.75 * h, 0.15 * w, 0.35 * d, 0.25 * h, a)], 0


def _buttons(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.8 * h, w / 2, d / 2, c),
            _box(fr, 0, 0.15 * d, z0 + 0.8 * h, z0 + h, 0.3 * w, 0.25 * d, a)], 0


def _paper_tail(fr, z0, w, d, h, c, a, solid):
    r = min(d, 0.55 * h) / 2
    return [_cap(fr, 0, 0, z0 + h - r, "x", w / 2, r, c),
            _box(fr, 0, r - 0.003, z0, z0 + h - r, 0.42 * w, 0.003, _shade(c, 0.97))], 0


def _lidded(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.85 * h, 0.48 * w, 0.48 * d, c, solid),
            _box(fr, 0, 0, z0 + 0.85 * h, z0 + h, w / 2, d / 2, a)], 0


def _flaps(fr, z0, w, d, h, c, a, solid):
    f = _shade(c, 0.9)
    return [_box(fr, 0, 0, z0, z0 + 0.8 * h, w / 2, d / 2, c, solid),
            _box(fr, 0, -d / 2 + 0.005, z0 + 0.8 * h, z0 + h, w / 2, 0.005, f),
            _box(fr, 0, d / 2 - 0.005, z0 + 0.8 * h, z0 + h, w / 2, 0.005, f)], 0


def _bar_posts(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0.3 * d, z0, z0 + h, w / 2, 0.2 * d, c),
            _box(fr, -0.46 * w, 0, z0 + 0.1 * h, z0 + 0.9 * h, 0.04 * w, d / 2, a),
            _box(fr, 0.46 * w, 0, z0 + 0.1 * h, z0 + 0.9 * h, 0.04 * w, d / 2, a)], 0


def _rod(fr, z0, w, d, h, c, a, solid):
    r = min(d, h) / 2
    return [_cap(fr, 0, 0, z0 + h / 2, "x", 0.45 * w, 0.7 * r, c),
            _sph(fr, -w / 2 + r, 0, z0 + h / 2, r, a),
            _sph(fr, w / 2 - r, 0, z0 + h / 2, r, a)], 0


def _post_rod(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, -0.35 * w, -0.3 * d, z0, z0 + h, 0.12 * w, 0.2 * d, a),
            _cap(fr, 0.05 * w, 0.2 * d, z0 + h / 2, "x", 0.45 * w, 0.3 * h, c)], 1


def _arm_ball(fr, z0, w, d, h, c, a, solid):
    r = min(0.1 * w, h / 2)
    return [_box(fr, -0.1 * w, 0, z0 + 0.25 * h, z0 + 0.75 * h, 0.4 * w, 0.3 * d, c),
            _sph(fr, w / 2 - r, 0, z0 + h / 2, r, a)], 0


def _curtain(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.96 * h, w / 2, d / 2, c),
            _cap(fr, 0, 0, z0 + h - 0.015, "x", w / 2, 0.015, a)], 0


def _pleated(fr, z0, w, d, h, c, a, solid):
    parts = [_box(fr, (k - 1) * w / 3, (d / 4) * (1 if k % 2 else -1), z0, z0 + 0.96 * h,
                  w / 6, d / 4, c if k % 2 == 0 else _shade(c, 0.9)) for k in range(3)]
    return parts + [_cap(fr, 0, 0, z0 + h - 0.015, "x", w / 2, 0.015, a)], 0


def _half_curtain(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, -0.225 * w, 0, z0, z0 + 0.96 * h, 0.275 * w, d / 2, c),
            _cap(fr, 0, 0, z0 + h - 0.015, "x", w / 2, 0.015, a)], 0


def _glass_rail(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.96 * h, w / 2, d / 2, c),
            _box(fr, 0, 0, z0 + 0.96 * h, z0 + h, w / 2, d / 2 + 0.005, a)], 0


def _glass_sliding(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, -0.225 * w, -d / 4, z0, z0 + 0.96 * h, 0.275 * w, d / 5, c),
            _box(fr, 0.225 * w, d / 4, z0, z0 + 0.96 * h, 0.275 * w, d / 5, c),
            _box(fr, 0, 0, z0 + 0.96 * h, z0 + h, w / 2, d / 2, a)], 0


def _glass_framed(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.96 * h, 0.47 * w, d / 3, c),
            _box(fr, -0.485 * w, 0, z0, z0 + h, 0.015 * w, d / 2, a),
            _box(fr, 0.485 * w, 0, z0, z0 + h, 0.015 * w, d / 2, a),
            _box(fr, 0, 0, z0 + 0.96 * h, z0 + h, 0.47 * w, d / 2, a)], 0


def _window_sill(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0 + 0.04, z0 + h, w / 2, d / 2, c),
            _box(fr, 0, 0.02, z0, z0 + 0.04, w / 2, d / 2 + 0.02, a)], 0


def _window_cross(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + h, w / 2, d / 2, c),
            _box(fr, 0, 0.004, z0, z0 + h, 0.03, d / 2, a),
            _box(fr, 0, 0.004, z0 + h / 2 - 0.03, z0 + h / 2 + 0.03, w / 2, d / 2, a)], 0


def _window_rails(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0 + 0.06, z0 + h - 0.06, w / 2, d / 2, c),
            _box(fr, 0, 0.004, z0, z0 + 0.06, w / 2, d / 2, a),
            _box(fr, 0, 0.004, z0 + h - 0.06, z0 + h, w / 2, d / 2, a)], 0


def _bezel(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + h, w / 2, d / 2, c),
            _box(fr, 0, d / 2 - 0.004, z0 + 0.07 * h, z0 + 0.93 * h, 0.46 * w, 0.005, _DARK)], 0


def _tv_stand(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0 + 0.12 * h, z0 + h, w / 2, 0.03, c),
            _box(fr, 0, 0, z0, z0 + 0.02, 0.2 * w, d / 2, a),
            _box(fr, 0, 0, z0 + 0.02, z0 + 0.12 * h, 0.04 * w, 0.02, a)], 0


def _capped(fr, z0, w, d, h, c, a, solid):
    r = min(w, d) / 2
    half = max(0.42 * h, _CAPSULE_MARGIN * r)
    return [_cap(fr, 0, 0, z0 + half, "z", half, r, c),
            _box(fr, 0, 0, z0 + 2 * half - 0.01, z0 + max(h, 2 * half + 0.02), 0.25 * w,
                 0.25 * d, a)], 0


def _pan(fr, z0, w, d, h, c, a, solid):
    r = min(0.12 * d, h / 2)
    return [_box(fr, -0.2 * w, 0, z0, z0 + h, 0.3 * w, d / 2, c),
            _cap(fr, 0.3 * w, 0, z0 + h - r, "x", 0.2 * w, r, a)], 0


def _pot(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.85 * h, 0.4 * w, d / 2, c),
            _box(fr, 0, 0, z0 + 0.85 * h, z0 + h, w / 2, 0.45 * d, a)], 0


def _potted(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.4 * h, 0.3 * w, 0.3 * d, a, solid),
            _ell(fr, 0, 0, z0 + 0.7 * h, w / 2, d / 2, 0.3 * h, c)], 1


def _bouquet(fr, z0, w, d, h, c, a, solid):
    r = min(w, d) / 2
    vr = 0.35 * min(w, d)
    half = max(0.3 * h, _CAPSULE_MARGIN * vr)
    return [_cap(fr, 0, 0, z0 + half, "z", half, vr, c),
            _sph(fr, 0, 0, z0 + h - r, r, a)], 0


# --- furniture-sized targets ---------------------------------------------------------------
def _chair(fr, z0, w, d, h, c, a, solid, under):
    """Seat slab (solid, on the floor's footprint), back, and what holds the seat up."""
    seat = 0.46
    back = _box(fr, 0, -d / 2 + 0.03, z0 + seat, z0 + h, w / 2, 0.03, _shade(c, 0.85))
    if under == "block":
        return [_box(fr, 0, 0, z0, z0 + seat, w / 2, d / 2, c, solid), back], 0
    parts = [_box(fr, 0, 0, z0 + seat - 0.04, z0 + seat, w / 2, d / 2, c, solid), back]
    if under == "legs":
        parts += [_box(fr, sx * (w / 2 - 0.025), sy * (d / 2 - 0.025), z0, z0 + seat - 0.04,
                       0.02, 0.02, c) for sx in (-1, 1) for sy in (-1, 1)]
    elif under == "panels":
        parts += [_box(fr, sx * (w / 2 - 0.015), 0, z0, z0 + seat - 0.04, 0.015, d / 2 - 0.02, c)
                  for sx in (-1, 1)]
    else:
        parts += [_cap(fr, 0, 0, z0 + (seat - 0.04) / 2, "z", (seat - 0.04) / 2, 0.03, a),
                  _ell(fr, 0, 0, z0 + 0.015, 0.4 * w, 0.4 * d, 0.015, a)]
    return parts, 0


def _table_top(fr, z0, w, d, h, c, solid):
    return _box(fr, 0, 0, z0 + h - 0.04, z0 + h, w / 2, d / 2, c, solid)


def _table_legs(fr, z0, w, d, h, c, a, solid):
    s = 0.025 if min(w, d) < 0.7 else 0.03
    return [_table_top(fr, z0, w, d, h, c, solid)] + [
        _box(fr, sx * (w / 2 - s - 0.02), sy * (d / 2 - s - 0.02), z0, z0 + h - 0.04, s, s, a)
        for sx in (-1, 1) for sy in (-1, 1)], 0


def _table_trestle(fr, z0, w, d, h, c, a, solid):
    return [_table_top(fr, z0, w, d, h, c, solid)] + [
        _box(fr, sx * 0.38 * w, 0, z0, z0 + h - 0.04, 0.025, 0.4 * d, a) for sx in (-1, 1)], 0


def _table_pedestal(fr, z0, w, d, h, c, a, solid):
    r = 0.07 * min(w, d)
    return [_table_top(fr, z0, w, d, h, c, solid),
            _cap(fr, 0, 0, z0 + (h - 0.04) / 2, "z", (h - 0.04) / 2, r, a),
            _box(fr, 0, 0, z0, z0 + 0.04, 0.25 * min(w, d), 0.25 * min(w, d), a)], 0


def _seat(fr, z0, w, d, h, c, solid):
    """A sofa's or armchair's base (solid footprint) and back."""
    seat = 0.5 * h
    bd = 0.2 * d
    return [_box(fr, 0, 0, z0, z0 + seat, w / 2, d / 2, c, solid),
            _box(fr, 0, -d / 2 + bd / 2, z0 + seat, z0 + h, w / 2, bd / 2, _shade(c, 0.85))]


def _box_arms(fr, z0, w, d, h, c, a, solid):
    aw = min(max(0.1 * w, 0.1), 0.2)
    arm = _shade(c, 0.92)
    return _seat(fr, z0, w, d, h, c, solid) + [
        _box(fr, sx * (w / 2 - aw / 2), 0, z0 + 0.5 * h, z0 + 0.72 * h, aw / 2, d / 2, arm)
        for sx in (-1, 1)], 0


def _round_arms(fr, z0, w, d, h, c, a, solid):
    r = min(0.09, 0.1 * w)
    arm = _shade(c, 0.92)
    return _seat(fr, z0, w, d, h, c, solid) + [
        _cap(fr, sx * (w / 2 - r), 0, z0 + 0.5 * h + 0.6 * r, "y", d / 2, r, arm)
        for sx in (-1, 1)], 0


def _armless(fr, z0, w, d, h, c, a, solid):
    return _seat(fr, z0, w, d, h, c, solid), 0


def _tub(fr, z0, w, d, h, c, a, solid):
    return [_box(fr, 0, 0, z0, z0 + 0.5 * h, w / 2, d / 2, c, solid),
            _ell(fr, 0, -0.3 * d, z0 + 0.55 * h, w / 2, 0.2 * d, 0.45 * h, _shade(c, 0.85)),
            _ell(fr, 0, 0.1 * d, z0 + 0.5 * h, 0.4 * w, 0.3 * d, 0.05, _tint(c, 0.15))], 0


def _bed(fr, z0, w, d, h, c, a, solid, pillows=1, footboard=False):
    """Frame (solid), duvet (the main geom), headboard, pillows and maybe a footboard."""
    base, head = 0.45, 0.08
    foot = 0.06 if footboard else 0.0
    y0 = -d / 2 + head + 0.32
    parts = [_box(fr, 0, 0, z0, z0 + base, w / 2, d / 2, a, solid),
             _box(fr, 0, (y0 + d / 2 - foot) / 2, z0 + base, z0 + base + 0.06,
                  w / 2, (d / 2 - foot - y0) / 2, c),
             _box(fr, 0, -d / 2 + head / 2, z0 + base, z0 + h, w / 2, head / 2, _shade(a, 0.8))]
    pw = w / pillows
    pillow = _tint(c, 0.6)
    parts += [_ell(fr, -w / 2 + pw * (k + 0.5), -d / 2 + head + 0.16, z0 + base + 0.07,
                   pw / 2 - 0.08, 0.15, 0.07, pillow) for k in range(pillows)]
    if footboard:
        parts.append(_box(fr, 0, d / 2 - foot / 2, z0 + base, z0 + 0.65, w / 2, foot / 2,
                          _shade(a, 0.8)))
    return parts, 1


def _lamp(fr, z0, w, d, h, c, a, solid, head):
    """A lamp: base plate (solid on the floor), stem, and a shade, globe or bowl on top."""
    base = 0.03
    r = max(0.008, 0.045 * w)
    hz = {"shade": min(0.15, 0.18 * h), "globe": min(w, d) / 2, "bowl": min(0.05, 0.08 * h)}[head]
    top = z0 + h - (2 * hz if head != "bowl" else hz)
    parts = [_box(fr, 0, 0, z0, z0 + base, 0.35 * w, 0.35 * d, a, solid),
             _cap(fr, 0, 0, (z0 + base + top) / 2 + 0.01, "z", (top - z0 - base) / 2 + 0.01, r, a)]
    if head == "globe":
        parts.append(_sph(fr, 0, 0, z0 + h - hz, hz, c))
    else:
        parts.append(_ell(fr, 0, 0, z0 + h - hz, w / 2, d / 2, hz, c))
    return parts, 2


#: Template name (as the catalog's variants name them) -> builder.
TEMPLATES = {
    "block": _block, "ball": _ball, "oval": _oval, "upright": _upright, "lying": _lying,
    "lying_y": _lying_y, "stem_ball": _stem_ball, "leaf_ball": _leaf_ball,
    "twin_oval": _twin_oval, "bells": _bells, "loaf_box": _loaf_box,
    "blade_handle": _blade_handle, "blade_caphandle": _blade_caphandle, "tines": _tines,
    "bowl_handle": _bowl_handle, "bowl_caphandle": _bowl_caphandle, "mug": _mug,
    "teacup": _teacup, "laptop_open": _laptop_open, "laptop_keys": _laptop_keys,
    "stacked": _stacked, "draped": _draped, "on_stand": _on_stand, "stack2": _stack2,
    "plunger_cup": partial(_plunger, cups=((1.0, 0.09),), knob=False),
    "plunger_bellows": partial(_plunger, cups=((1.0, 0.08), (0.8, 0.07)), knob=False),
    "plunger_knob": partial(_plunger, cups=((1.0, 0.09),), knob=True),
    "framed": _framed, "tuft": _tuft, "buttons": _buttons,
    "paper_tail": _paper_tail, "lidded": _lidded, "flaps": _flaps, "bar_posts": _bar_posts,
    "rod": _rod, "post_rod": _post_rod, "arm_ball": _arm_ball, "curtain": _curtain,
    "pleated": _pleated, "half_curtain": _half_curtain, "glass_rail": _glass_rail,
    "glass_sliding": _glass_sliding, "glass_framed": _glass_framed, "window_sill": _window_sill,
    "window_cross": _window_cross, "window_rails": _window_rails, "bezel": _bezel,
    "tv_stand": _tv_stand, "capped": _capped, "pan": _pan, "pot": _pot, "potted": _potted,
    "bouquet": _bouquet,
    "chair_legs": partial(_chair, under="legs"), "chair_panels": partial(_chair, under="panels"),
    "chair_pedestal": partial(_chair, under="pedestal"),
    "chair_block": partial(_chair, under="block"),
    "table_legs": _table_legs, "table_trestle": _table_trestle, "table_pedestal": _table_pedestal,
    "box_arms": _box_arms, "round_arms": _round_arms, "armless": _armless, "tub": _tub,
    "bed": _bed, "bed_pillows": partial(_bed, pillows=2),
    "bed_footboard": partial(_bed, footboard=True),
    "lamp_shade": partial(_lamp, head="shade"), "lamp_globe": partial(_lamp, head="globe"),
    "lamp_bowl": partial(_lamp, head="bowl"),
}
for _spec in (*TARGETS.values(), *CLUTTER.values()):
    for _variant, (_template, _dims) in _spec.variants.items():
        if _template not in TEMPLATES:
            raise ImportError(f"catalog: {_spec.name} variant {_variant!r} uses template "
                              f"{_template!r}, which parts.py does not define")


def object_parts(spec: ObjectSpec, fr: Frame, z0: float, solid: bool, look: Look
                 ) -> tuple[list[Part], int]:
    """Parts of one instance of ``spec`` in the look drawn for it, and its main part's index."""
    template = spec.variants[look.variant][0] if look.variant in spec.variants else look.variant
    w, d, h = look.dims
    return TEMPLATES[template](fr, z0, w, d, h, look.colour, look.accent, solid)


def target_parts(name: str, fr: Frame, z0: float, solid: bool, look: Look | None = None
                 ) -> tuple[list[Part], int]:
    """Parts of a target instance (``look`` default: ``default_look``) and its main index."""
    spec = TARGETS[name]
    return object_parts(spec, fr, z0, solid, look or default_look(spec))


def furniture_parts(name: str, fr: Frame, dims=None) -> list[Part]:
    """Parts of a piece of non-target furniture standing on the floor (or hung on a wall)."""
    spec = FURNITURE[name]
    w, d, h = dims if dims is not None else spec.dims
    c = spec.rgba
    if name == "Toilet":
        tank = FURNITURE["ToiletTank"]
        tw, td, th = tank.dims
        return [fr.part("box", 0, td / 2, h / 2, w / 2, d / 2 - td / 2, h / 2, c, True),
                fr.part("box", 0, -d / 2 + td / 2, (th + h) / 2, tw / 2, td / 2,
                        (th + h) / 2, _shade(c, 0.97), True)]
    if name == "Vanity":
        return [fr.part("box", 0, 0, h / 2, w / 2, d / 2, h / 2, c, True),
                fr.part("ellipsoid", 0, 0.03, h, 0.22, 0.16, 0.05, _WHITE)]
    if name == "Bathtub":
        return [fr.part("box", 0, 0, h / 2, w / 2, d / 2, h / 2, c, True),
                fr.part("box", 0, 0, h + 0.002, w / 2 - 0.08, d / 2 - 0.08, 0.002,
                        (0.80, 0.88, 0.92, 1.0))]
    if name in ("Mirror", "Door", "Rug"):
        return [fr.part("box", 0, 0, h / 2, w / 2, d / 2, h / 2, c, False)]
    return [fr.part("box", 0, 0, h / 2, w / 2, d / 2, h / 2, c, True)]


def counter_parts(fr: Frame, width: float, kind: str) -> list[Part]:
    """A counter piece: plain, with a stove top, or with a sink basin."""
    spec = FURNITURE["CounterTop"]
    _, d, h = spec.dims
    parts = [fr.part("box", 0, 0, h / 2, width / 2, d / 2, h / 2, spec.rgba, True)]
    if kind == "stove":
        s = FURNITURE["Stove"]
        parts.append(fr.part("box", 0, 0, h + 0.01, s.dims[0] / 2 - 0.02, s.dims[1] / 2 - 0.02,
                             0.01, s.rgba))
    elif kind == "sink":
        s = FURNITURE["Sink"]
        parts.append(fr.part("box", 0, 0.02, h + 0.003, s.dims[0] / 2, s.dims[1] / 2, 0.003, s.rgba))
    return parts
