"""Renderers: the images of views, one at a time or in batches.

A ``View`` is what a camera sees (the posed geometry of its scene, that scene's row of the
caster's plan, the camera pose and the scene index); a ``Renderer`` turns views into the
observation's images (``render.shade_hits``: ``rgb``, ``depth``, optionally
``segmentation``). ``make_renderer`` is the one factory that picks how batches are cast from
an ``EnvConfig`` (``gesjax.machine.ray_setup``): the XLA caster vmapped, the strip culler
(``sim.culling``) or the Pallas kernel (``sim.ray_kernel``). Any object with ``one``,
``batch`` and ``few`` can stand in (benchmarks pass their own to ``GesThorEnv``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gesjax import machine
from gesjax.sim.culling import StripCuller
from gesjax.sim.ray_kernel import BatchKernel
from gesjax.sim.raycast import Caster, SceneGeometry
from gesjax.sim.render import render, shade_hits


class View(NamedTuple):
    """One camera view (a leading batch axis on every leaf for a batch of views)."""

    geom: SceneGeometry
    plan: dict               # the scene's row of ``Caster.plan``
    x: jnp.ndarray
    y: jnp.ndarray
    yaw: jnp.ndarray
    scene: jnp.ndarray       # int32 scene index


class Renderer:
    """Renders with the fused caster: each view cast alone (``one``); a batch as ``one``
    vmapped, or, where ``keys`` is set (a ``StripCuller`` or ``BatchKernel``), from the
    nearest-hit keys it casts for the whole batch. The images are the same every way."""

    #: The kernel of ``gesjax.machine.ray_setup`` this renderer casts batches with.
    kernel = "xla"

    def __init__(self, caster: Caster, resolution: int, segmentation: bool = False, keys=None):
        self.caster, self.resolution, self.segmentation = caster, resolution, segmentation
        self.keys = keys

    def one(self, view: View) -> dict:
        """The images of one view."""
        return render(self.caster, view.geom, view.x, view.y, view.yaw, self.resolution,
                      view.plan, segmentation=self.segmentation)

    def batch(self, views: View) -> dict:
        """The images of a batch of views (leading axis N)."""
        if self.keys is None:
            return jax.vmap(self.one)(views)
        keys = self.keys.batch_keys(views.geom, views.x, views.y, views.yaw, self.resolution,
                                    views.plan)
        hits = jax.vmap(self.caster.finish, in_axes=(0, 0, 0, 0, 0, None))(
            keys, views.geom, views.x, views.y, views.yaw, self.resolution)
        return jax.vmap(lambda g, h: shade_hits(g, h, self.segmentation))(views.geom, hits)

    def few(self, views: View) -> dict:
        """The images of a small group of views (finished envs, num_envs // 32 of them): each
        cast alone, where culling would pay little."""
        return jax.vmap(self.one)(views)


class CulledRenderer(Renderer):
    """Casts batches in strips, each against the geoms that can show in it
    (``culling.StripCuller`` with ``fraction`` of each group's geoms as its budget)."""

    def __init__(self, caster: Caster, resolution: int, segmentation: bool, plan: dict,
                 fraction: float):
        super().__init__(caster, resolution, segmentation, StripCuller(caster, plan, fraction))


class KernelRenderer(Renderer):
    """Casts batches, small groups included, through the Pallas kernel
    (``ray_kernel.BatchKernel``; ``kernel`` its options)."""

    kernel = "pallas"

    def __init__(self, caster: Caster, resolution: int, segmentation: bool = False, **kernel):
        super().__init__(caster, resolution, segmentation, BatchKernel(caster, **kernel))

    def few(self, views: View) -> dict:
        return self.batch(views)


def make_renderer(cfg, caster: Caster, plan: dict) -> Renderer:
    """The renderer of an ``EnvConfig``: its ray kernel and cull fraction as
    ``gesjax.machine.ray_setup`` resolves them (what every env, run and benchmark uses)."""
    kernel, fraction = machine.ray_setup(cfg.resolution, cfg.ray_kernel, cfg.cull_fraction)
    if kernel == "pallas":
        return KernelRenderer(caster, cfg.resolution, cfg.segmentation)
    if fraction:
        return CulledRenderer(caster, cfg.resolution, cfg.segmentation, plan, fraction)
    return Renderer(caster, cfg.resolution, cfg.segmentation)
