"""The fused caster's min-reduction for a whole batch of images as one Pallas kernel.

``Caster.nearest_keys`` vmapped over a batch leaves the loop over geoms to XLA, which keeps the
running minimum image in memory: each step over ``unroll`` geoms reads and writes every pixel's
key again. Here one kernel program holds a T x T tile of one image's keys on the chip and loops
over that image's geoms, each group only up to its scene's own count (``Caster.plan``), so the
tile is written once. The per-geom constants are the caster's own (``Caster.group_consts``),
computed by XLA before the kernel, and the per-geom tests are the caster's (``yaw_box_t``,
``Caster.surface_t``, ``Caster.pack``): the keys are ``Caster.nearest_keys``'s up to float
rounding (two compilers may contract multiply-adds differently, which can move a t by a step
of the packed key).

On a GPU the kernel compiles through Triton; on other backends it runs in Pallas's interpreter
(slow, for tests only).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import pallas as pl

from gesjax.sim import camera
from gesjax.sim.culling import CULL_MARGIN, sphere_meets_pyramid
from gesjax.sim.raycast import MISS_KEY, GROUPS, Caster, SceneGeometry, count_key, yaw_box_t

DEFAULT_TILE = 32
DEFAULT_WARPS = 4
#: Per-geom row of the non-yaw groups: local origin (3), local forward/right/up (9), size (3),
#: visible (1).
_ROW = 16


def _pow2(n: int) -> int:
    return 1 << max(0, int(n - 1).bit_length())


def _pad_axis(a, axis: int, size: int):
    """``a`` padded along ``axis`` to ``size`` by repeating its last entry (a repeated geom
    or pixel offset never changes a minimum; padded pixels are cropped)."""
    pad = size - a.shape[axis]
    if pad == 0:
        return a
    last = jax.lax.slice_in_dim(a, a.shape[axis] - 1, a.shape[axis], axis=axis)
    return jnp.concatenate([a, jnp.repeat(last, pad, axis=axis)], axis=axis)


def _padded_offsets(resolution: int, tile: int):
    u, v = camera.pixel_offsets(resolution)
    size = -(-resolution // tile) * tile
    pad = lambda a: np.concatenate([a, np.repeat(a[-1:], size - len(a))])  # noqa: E731
    return pad(u), pad(v), size


def _general_rows(c: dict):
    """float32[K, 16] rows of a non-yaw group's constants (``_ROW`` layout)."""
    k = c["o"].shape[0]
    return jnp.concatenate([c["o"], c["basis"].reshape(k, 9), c["size"],
                            c["visible"].astype(jnp.float32)[:, None]], axis=1)


class BatchKernel:
    """Nearest-hit keys of a batch of images with one kernel (``batch_keys``). ``tile``: the side of
    the pixel tile a program holds (a power of two); ``num_warps``: Triton warps a program;
    ``cull_tiles``: a program skips the geoms that no ray of its tile can hit (a uniform
    branch per geom: yaw boxes by the hulls of the tile's column and row intervals, other
    geoms but ellipsoids by their bounding sphere against the tile's pyramid of rays);
    ``cull_images``: before the kernel, each image's geoms are reordered so that those any of
    its rays can hit come first (the same conservative tests over the whole image, ellipsoids
    by their bounding sphere), and its programs loop over those alone, so geoms out of view
    cost nothing however many a room holds;
    ``interpret``: run in Pallas's interpreter (None: off on a GPU, on elsewhere)."""

    def __init__(self, caster: Caster, tile: int = DEFAULT_TILE, num_warps: int = DEFAULT_WARPS,
                 cull_tiles: bool = True, cull_images: bool = True, interpret: bool | None = None):
        if tile < 1 or tile & (tile - 1):
            raise ValueError(f"tile must be a power of two, got {tile!r}")
        self.caster = caster
        self.tile = tile
        self.num_warps = num_warps
        self.cull_tiles = bool(cull_tiles)
        self.cull_images = bool(cull_images)
        self.interpret = jax.default_backend() != "gpu" if interpret is None else interpret

    def _inputs(self, geom, frame, u, v, plan, span):
        """Per env (vmapped by ``batch_keys``): {group: arrays for the kernel} of the groups with
        geoms, and int32[8] per-group counts."""
        caster = self.caster
        counts, groups = [], {}
        for name in GROUPS:
            idx = caster.groups[name] if plan is None else plan[name]
            k = idx.shape[0]
            counts.append(jnp.asarray(k if plan is None else plan[count_key(name)], jnp.int32))
            if k == 0:
                continue
            idx = jnp.asarray(idx, jnp.int32)
            c = caster.group_consts(name, idx, geom, frame, u, v)
            width = _pow2(k)
            if name == "yaw_box":
                arrays = (jnp.stack([c["col_near"], c["col_far"]]),             # [2, K, R]
                          jnp.stack([c["row_near"], c["row_far"]]), c["id"])
                axes = (1, 1, 0)
            else:
                arrays, axes = (_general_rows(c), c["id"]), (0, 0)
            if self.cull_images:
                shown = _in_image(name, c, geom, idx, frame, span) & (jnp.arange(k) < counts[-1])
                order = jnp.argsort(~shown, stable=True)       # the geoms it can show first
                arrays = tuple(jnp.take(a, order, axis=ax) for a, ax in zip(arrays, axes))
                counts[-1] = shown.sum().astype(jnp.int32)
            groups[name] = tuple(_pad_axis(a, ax, width) for a, ax in zip(arrays, axes))
        counts = jnp.stack(counts + [jnp.zeros((), jnp.int32)] * (8 - len(counts)))
        return groups, counts

    def batch_keys(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan=None):
        """int32[N, R, R] keys, equal to ``Caster.nearest_keys`` per image; every argument but
        ``resolution`` has a leading batch axis N (``plan``: per-env rows of ``Caster.plan``,
        or None for all geoms)."""
        resolution = camera.check_resolution(resolution)
        self.caster.check_geometry(jax.tree.map(lambda a: a[0], geom))
        t = self.tile
        u, v, size = _padded_offsets(resolution, t)
        frames = jax.vmap(camera.camera_frame)(x, y, yaw)
        span = (float(u.min()), float(u.max()), float(v.min()), float(v.max()))
        inputs = lambda g, f, uu, vv, p: self._inputs(g, f, uu, vv, p, span)  # noqa: E731
        groups, counts = jax.vmap(inputs, in_axes=(0, 0, None, None, 0 if plan else None))(
            geom, frames, u, v, plan)
        n = x.shape[0]
        names = [g for g in GROUPS if g in groups]
        args, specs = [jnp.asarray(u), jnp.asarray(v), counts], [
            pl.BlockSpec((t,), lambda b, i, j: (j,)),
            pl.BlockSpec((t,), lambda b, i, j: (i,)),
            pl.BlockSpec((1, 8), lambda b, i, j: (b, 0))]
        for name in names:
            arrays = groups[name]
            width = arrays[-1].shape[1]
            args += list(arrays)
            if name == "yaw_box":
                specs += [pl.BlockSpec((1, 2, width, t), lambda b, i, j: (b, 0, 0, j)),
                          pl.BlockSpec((1, 2, width, t), lambda b, i, j: (b, 0, 0, i)),
                          pl.BlockSpec((1, width), lambda b, i, j: (b, 0))]
            else:
                specs += [pl.BlockSpec((1, width, _ROW), lambda b, i, j: (b, 0, 0)),
                          pl.BlockSpec((1, width), lambda b, i, j: (b, 0))]
        params = None
        if not self.interpret:
            from jax.experimental.pallas import triton as pl_triton
            params = pl_triton.CompilerParams(num_warps=self.num_warps, num_stages=1)
        out = pl.pallas_call(
            self._kernel(names), out_shape=jax.ShapeDtypeStruct((n, size, size), jnp.int32),
            grid=(n, size // t, size // t), in_specs=specs,
            out_specs=pl.BlockSpec((1, t, t), lambda b, i, j: (b, i, j)),
            interpret=self.interpret, compiler_params=params, name="gesjax_nearest_keys")(*args)
        return out[:, :resolution, :resolution]

    def _kernel(self, names):
        caster = self.caster

        def kernel(u_ref, v_ref, count_ref, *refs):
            out_ref = refs[-1]
            u, v = u_ref[...], v_ref[...]
            uu, vv = u[None, :], v[:, None]
            span = (jnp.min(u), jnp.max(u), jnp.min(v), jnp.max(v))    # the tile's rays
            key = jnp.full((self.tile, self.tile), MISS_KEY, jnp.int32)
            pos = 0
            for name in names:
                if name == "yaw_box":
                    load, test, meets = _yaw_box_test(caster, *refs[pos:pos + 3])
                    pos += 3
                else:
                    load, test, meets = _surface_test(caster, name, uu, vv, span,
                                                      *refs[pos:pos + 2])
                    pos += 2
                cull = self.cull_tiles and meets is not None

                def body(k, key, load=load, test=test, meets=meets, cull=cull):
                    geom_k = load(k)                 # read once, by the test and the cull
                    if not cull:
                        return test(geom_k, key)
                    return jax.lax.cond(meets(geom_k), test, lambda g, key: key, geom_k, key)
                key = jax.lax.fori_loop(0, count_ref[0, GROUPS.index(name)], body, key)
            out_ref[0] = key

        return kernel


def _in_image(name, c, geom, idx, frame, span):
    """bool[K]: whether any ray of the image can hit each geom of a group (``group_consts``
    ``c``): the tile culls' tests over the whole image (yaw boxes by their column and row
    intervals, other geoms by a bounding sphere against the image's pyramid of rays)."""
    if name == "yaw_box":
        near = jnp.maximum(c["col_near"].min(axis=1), c["row_near"].min(axis=1))
        far = jnp.minimum(c["col_far"].max(axis=1), c["row_far"].max(axis=1))
        return (near <= far) & (far >= 0)
    size = geom.size[idx]
    radius = {"box": jnp.linalg.norm(size, axis=1), "sphere": size[:, 0],
              "capsule": size[:, 0] + size[:, 1], "ellipsoid": size.max(axis=1)}[name]
    rel = geom.xpos[idx] - frame.origin[None, :]
    a, b, w = (rel @ axis for axis in (frame.forward, frame.right, frame.up))
    return c["visible"] & sphere_meets_pyramid(a, b, w, radius + CULL_MARGIN, *span)


def _yaw_box_test(caster, cols, rows, ids):
    """(load(k) -> yaw box k's tile intervals and id, test(box, key) -> key with its hits,
    meets(box): whether any ray of the tile can hit it): one tile's column and row intervals
    meet only if their hulls do."""
    def load(k):
        return cols[0, 0, k, :], cols[0, 1, k, :], rows[0, 0, k, :], rows[0, 1, k, :], ids[0, k]

    def test(box, key):
        col_near, col_far, row_near, row_far, gid = box
        t = yaw_box_t(col_near[None, :], col_far[None, :], row_near[:, None], row_far[:, None])
        return jnp.minimum(key, caster.pack(t, gid))

    def meets(box):
        col_near, col_far, row_near, row_far, _ = box
        near = jnp.maximum(jnp.min(col_near), jnp.min(row_near))
        far = jnp.minimum(jnp.max(col_far), jnp.max(row_far))
        return (near <= far) & (far >= 0)

    return load, test, meets


def _surface_test(caster, name, uu, vv, span, consts, ids):
    """(load(k) -> geom k's ``_ROW`` constants and id, test(geom, key) -> key with its hits,
    meets(geom): whether its bounding sphere meets the tile's pyramid of rays, or None for
    ellipsoids, whose local frame is scaled) of a group other than the yaw boxes."""
    def load(k):
        return [consts[0, k, j] for j in range(_ROW)], ids[0, k]

    def test(geom, key):
        r, gid = geom
        d = tuple(r[3 + i] + uu * r[6 + i] + vv * r[9 + i] for i in range(3))
        t = caster.surface_t(name, tuple(r[0:3]), d, tuple(r[12:15]))
        t = jnp.where(r[15] > 0, t, jnp.inf)
        return jnp.minimum(key, caster.pack(t, gid))

    def meets(geom):
        r, _ = geom
        o, size = r[0:3], r[12:15]
        # the geom's centre (its local origin) from the camera, along forward, right and up
        a, b, w = (-(o[0] * r[3 + 3 * i] + o[1] * r[4 + 3 * i] + o[2] * r[5 + 3 * i])
                   for i in range(3))
        radius = {"box": jnp.sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2]),
                  "sphere": size[0], "capsule": size[0] + size[1]}[name] + CULL_MARGIN
        return sphere_meets_pyramid(a, b, w, radius, *span)

    return load, test, (None if name == "ellipsoid" else meets)
