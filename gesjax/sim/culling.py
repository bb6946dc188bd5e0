"""Strip culling for the fused ray caster: each image is cast in vertical strips of
``STRIP_WIDTH`` columns, each against only the geoms whose bounding sphere meets that strip's
view pyramid (at most a fixed budget per geom group), which is where most of a room is not.

The images are exactly those of ``Caster.cast``: a geom that no ray of a strip can hit never
changes that strip's nearest hits, and a strip with more candidates than a group's budget is
cast again against all of its scene's geoms (``map_selected`` over the overflowing strips of the
whole batch, so its cost follows how many overflow, not the worst env's count).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.selected import map_selected
from gesjax.sim import camera
from gesjax.sim.raycast import BOX, CAPSULE, GROUPS, SPHERE, Caster, SceneGeometry, count_key

STRIP_WIDTH = 8
CULL_MARGIN = 1e-3   # metres added to every bounding radius (rounding of the pyramid test)


def bounding_radius(geom_type, size):
    """float32[G]: the radius of a sphere about each geom's centre that holds the geom."""
    geom_type = jnp.asarray(geom_type)
    return jnp.select([geom_type == BOX, geom_type == SPHERE, geom_type == CAPSULE],
                      [jnp.linalg.norm(size, axis=-1), size[..., 0], size[..., 0] + size[..., 1]],
                      jnp.max(size, axis=-1))


def strip_offsets(resolution: int) -> np.ndarray:
    """float32[S, STRIP_WIDTH]: the column offsets of each strip (the last strip is padded by
    repeating the image's last column; ``assemble`` crops it)."""
    u, _ = camera.pixel_offsets(resolution)
    strips = -(-resolution // STRIP_WIDTH)
    pad = strips * STRIP_WIDTH - resolution
    return np.concatenate([u, np.repeat(u[-1:], pad)]).reshape(strips, STRIP_WIDTH)


def assemble(strip_keys, resolution: int):
    """int32[R, R] image keys from int32[S, R, STRIP_WIDTH] strip keys."""
    s, r, w = strip_keys.shape
    return jnp.transpose(strip_keys, (1, 0, 2)).reshape(r, s * w)[:, :resolution]


def in_pyramid(rel, radius, frame, u_lo, u_hi, v_lo, v_hi):
    """bool[K]: spheres (centres ``rel`` [K, 3] relative to the camera, ``radius`` [K]) that
    meet the pyramid of rays ``forward + u right + v up`` with u in [u_lo, u_hi], v in
    [v_lo, v_hi] (t >= 0), tested against its four side planes."""
    # Multiply-adds, not matmuls: a GPU runs float32 matmuls in TF32 by default.
    a, b, w = (jnp.sum(rel * axis, axis=-1) for axis in (frame.forward, frame.right, frame.up))
    return sphere_meets_pyramid(a, b, w, radius, u_lo, u_hi, v_lo, v_hi)


def sphere_meets_pyramid(a, b, w, radius, u_lo, u_hi, v_lo, v_hi):
    """``in_pyramid`` for a sphere centre given by its camera-frame coordinates: ``a`` along
    forward, ``b`` along right, ``w`` along up (any broadcasting shapes)."""
    def inside(offset_lo, offset_hi, x):   # signed distances to the planes of one axis
        lo = (x - offset_lo * a) * jax.lax.rsqrt(1.0 + offset_lo * offset_lo)
        hi = (offset_hi * a - x) * jax.lax.rsqrt(1.0 + offset_hi * offset_hi)
        return (lo >= -radius) & (hi >= -radius)

    return inside(u_lo, u_hi, b) & inside(v_lo, v_hi, w)


class StripCuller:
    """Culls and casts with one ``Caster`` and its per-scene ``plan``. ``fraction``: each
    group's budget per strip, as a fraction of the plan's width for that group (at least 1).
    ``recast_share``: overflowing strips are cast again in groups of this share of the batch's
    strips (one group in the common case, more when more overflow)."""

    def __init__(self, caster: Caster, plan: dict, fraction: float, recast_share: float = 1 / 32):
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"cull fraction must be in (0, 1], got {fraction!r}")
        self.caster = caster
        self.recast_share = recast_share
        self.budget = {g: max(1, math.ceil(fraction * plan[g].shape[-1])) if plan[g].shape[-1]
                       else 0 for g in GROUPS}

    @staticmethod
    def _candidates(geom: SceneGeometry, frame, radius, plan, group, u_strip, v):
        """(geom ids int32[W], bool[W]): a group's plan row and which of its own geoms meet
        one strip's view pyramid."""
        idx = jnp.asarray(plan[group])
        own = jnp.arange(idx.shape[0]) < plan[count_key(group)]
        return idx, own & in_pyramid(geom.xpos[idx] - frame.origin, radius[idx], frame,
                                     u_strip[0], u_strip[-1], v[-1], v[0])

    def _strip_lists(self, geom: SceneGeometry, frame, radius, plan, u_strip, v):
        """{group: (geom ids, valid)} of one strip's candidates, and whether any group had
        more than its budget."""
        lists, overflow = {}, jnp.zeros((), bool)
        for g in GROUPS:
            budget = self.budget[g]
            if budget == 0:
                lists[g] = (jnp.asarray(plan[g]), None)
                continue
            idx, hit = self._candidates(geom, frame, radius, plan, g, u_strip, v)
            count = jnp.sum(hit.astype(jnp.int32))
            pick = jnp.nonzero(hit, size=budget, fill_value=0)[0]
            lists[g] = (idx[pick], jnp.arange(budget) < count)
            overflow |= count > budget
        return lists, overflow

    def _radius(self, geom: SceneGeometry):
        return bounding_radius(self.caster.geom_type, geom.size) + CULL_MARGIN

    def candidate_counts(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan) -> dict:
        """{group: int32[S]}: how many of one image's geoms of each group meet each strip's
        view pyramid (what a cull fraction's budget must hold for the strip not to be recast);
        groups with an empty plan are left out."""
        frame = camera.camera_frame(x, y, yaw)
        _, v = camera.pixel_offsets(resolution)
        radius = self._radius(geom)
        groups = [g for g in GROUPS if plan[g].shape[-1]]

        def strip(u_strip):
            return {g: jnp.sum(self._candidates(geom, frame, radius, plan, g, u_strip, v)[1]
                               .astype(jnp.int32)) for g in groups}

        return jax.vmap(strip)(jnp.asarray(strip_offsets(resolution)))

    def culled_strip_keys(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan):
        """One image's strip keys int32[S, R, STRIP_WIDTH], each strip against its culled
        geoms, and bool[S]: the strips whose candidates overflowed a budget (their keys are
        incomplete)."""
        frame = camera.camera_frame(x, y, yaw)
        _, v = camera.pixel_offsets(resolution)
        radius = self._radius(geom)

        def strip(u_strip):
            lists, overflow = self._strip_lists(geom, frame, radius, plan, u_strip, v)
            return self.caster.keys_for(geom, frame, u_strip, v, lists), overflow

        return jax.vmap(strip)(jnp.asarray(strip_offsets(resolution)))

    def full_strip_keys(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan, strip):
        """Keys int32[R, STRIP_WIDTH] of strip ``strip`` against all of the scene's geoms."""
        frame = camera.camera_frame(x, y, yaw)
        _, v = camera.pixel_offsets(resolution)
        u_strip = jnp.asarray(strip_offsets(resolution))[strip]
        return self.caster.keys_for(geom, frame, u_strip, v, {g: (plan[g], None) for g in GROUPS})

    def batch_keys(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan):
        """Image keys int32[N, R, R] of a batch (leading axis N on every argument but
        ``resolution``), equal to ``Caster.nearest_keys`` per image."""
        resolution = camera.check_resolution(resolution)
        self.caster.check_geometry(jax.tree.map(lambda a: a[0], geom))
        keys, overflow = jax.vmap(self.culled_strip_keys, in_axes=(0, 0, 0, 0, None, 0))(
            geom, x, y, yaw, resolution, plan)
        n, strips = overflow.shape
        flat = keys.reshape((n * strips,) + keys.shape[2:])
        rows = jnp.arange(n * strips)

        def recast(row):   # rows of (env, strip) whose culled candidates overflowed
            env, s = row // strips, row % strips
            pick = lambda a: a[env]  # noqa: E731
            return jax.vmap(self.full_strip_keys, in_axes=(0, 0, 0, 0, None, 0, 0))(
                jax.tree.map(pick, geom), x[env], y[env], yaw[env], resolution,
                jax.tree.map(pick, plan), s)

        flat = map_selected(recast, overflow.reshape(-1), max(1, int(self.recast_share * n * strips)), flat, rows)
        keys = flat.reshape(keys.shape)
        return jax.vmap(assemble, in_axes=(0, None))(keys, resolution)
