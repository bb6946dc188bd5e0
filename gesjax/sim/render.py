"""RGB-D (and optional instance segmentation) images from the fused ray caster.

Colour is the geom's rgba times a half-Lambert term against one fixed light (every face
orientation gets its own shade, so box faces read apart) and a slight fall-off with distance.
Depth is planar depth clipped to 0-10 m and mapped linearly to [0, 1]; a miss reads 1.
"""

import jax.numpy as jnp
import numpy as np

from gesjax.sim.raycast import Caster, RayHits, SceneGeometry

MAX_DEPTH = 10.0
LIGHT_DIRECTION = np.array([0.36, 0.52, 0.77]) / np.linalg.norm([0.36, 0.52, 0.77])
AMBIENT = 0.25
DISTANCE_FALLOFF = 0.25        # brightness lost at MAX_DEPTH
BACKGROUND_RGB = np.zeros(3, np.float32)


def shade(normal, t):
    """Brightness in [0, 1] per pixel from unit normals [..., 3] and hit distances [...]."""
    light = [float(c) for c in LIGHT_DIRECTION]
    facing = 0.5 + 0.5 * (normal[..., 0] * light[0] + normal[..., 1] * light[1]
                          + normal[..., 2] * light[2])
    falloff = 1.0 - DISTANCE_FALLOFF * jnp.clip(t, 0.0, MAX_DEPTH) / MAX_DEPTH
    return (AMBIENT + (1.0 - AMBIENT) * facing) * falloff


def render(caster: Caster, geom: SceneGeometry, x, y, yaw, resolution: int, plan=None,
           segmentation: bool = False) -> dict:
    """One agent view: ``rgb`` float32[R, R, 3] in [0, 1], ``depth`` float32[R, R, 1] in
    [0, 1], and with ``segmentation`` also ``segmentation`` int32[R, R] (geom id, -1 on a
    miss). Pose and plan as in ``Caster.cast``; vmap for a batch."""
    return shade_hits(geom, caster.cast(geom, x, y, yaw, resolution, plan), segmentation)


def shade_hits(geom: SceneGeometry, hits: RayHits, segmentation: bool = False) -> dict:
    """The images of one view's ray hits (``render``'s output)."""
    hit = hits.geom >= 0
    colour = geom.rgba[jnp.maximum(hits.geom, 0), :3] * shade(hits.normal, hits.t)[..., None]
    rgb = jnp.where(hit[..., None], jnp.clip(colour, 0.0, 1.0), jnp.asarray(BACKGROUND_RGB))
    depth = jnp.where(hit, jnp.clip(hits.t, 0.0, MAX_DEPTH) / MAX_DEPTH, 1.0)
    out = {"rgb": rgb.astype(jnp.float32), "depth": depth[..., None].astype(jnp.float32)}
    if segmentation:
        out["segmentation"] = hits.geom
    return out
