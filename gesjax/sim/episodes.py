"""Episodes sampled on device: scene, target instance, start cell (far from the instance's
success set: ``gesjax.scenes.starts``) and heading, the human, the persona and the gesture
randomness. One ``Episode`` is everything that fixes an episode,
so a saved record replays it exactly."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.gestures import NUM_INTERVENTIONS
from gesjax.scenes import CELL_SIZE
from gesjax.sim import human
from gesjax.sim.physics import NUM_HEADINGS

#: The human stands at least this far (metres) from the agent's start.
HUMAN_MIN_DISTANCE = 1.0


class Episode(NamedTuple):
    """One episode's fixed facts (scalars; stacked with a leading axis for sets)."""

    scene: jnp.ndarray          # int32 index into the env's SceneBatch
    instance: jnp.ndarray       # int32 target instance within the scene
    category: jnp.ndarray       # int32 target category id
    start_xy: jnp.ndarray       # float32[2] agent start (a cell centre)
    start_heading: jnp.ndarray  # int32 heading index (× 15°)
    shortest_path: jnp.ndarray  # float32 geodesic metres from the start
    human_xy: jnp.ndarray       # float32[2]
    human_yaw: jnp.ndarray      # float32 radians
    persona: jnp.ndarray        # int32 index into the env's personas
    gesture_key: jnp.ndarray    # uint32[2] PRNG key data of the episode's gestures
    gesture_id: jnp.ndarray     # int32 the rejective gesture of this episode


class SceneTables(NamedTuple):
    """The SceneBatch arrays the env needs on device (see docs/interfaces.md)."""

    target_category: jnp.ndarray   # int32[S, I]
    target_geom: jnp.ndarray       # int32[S, I]
    target_pos: jnp.ndarray        # float32[S, I, 3]
    target_extent: jnp.ndarray     # float32[S, I, 3]
    target_valid: jnp.ndarray      # bool[S, I]
    grid_origin: jnp.ndarray       # float32[S, 2]
    start_mask: jnp.ndarray        # bool[S, GH, GW]
    human_mask: jnp.ndarray        # bool[S, GH, GW]
    success_mask: jnp.ndarray      # bool[S, I, GH, GW]
    geodesic: jnp.ndarray          # float32[S, I, GH, GW]
    start_weight: jnp.ndarray      # float32[S, I, GH, GW] (gesjax.scenes.starts)
    geom_instance: jnp.ndarray     # int32[S, G]


def scene_tables(batch) -> SceneTables:
    """Device arrays of a SceneBatch; fails naming a scene that cannot host an episode."""
    for s, name in enumerate(batch.names):
        if not np.asarray(batch.start_mask[s]).any():
            raise ValueError(f"scene {name}: start_mask has no cell")
        if not np.asarray(batch.target_valid[s]).any():
            raise ValueError(f"scene {name}: no target instance")
    f32, i32 = jnp.float32, jnp.int32
    return SceneTables(
        target_category=jnp.asarray(batch.target_category, i32),
        target_geom=jnp.asarray(batch.target_geom, i32),
        target_pos=jnp.asarray(batch.target_pos, f32),
        target_extent=jnp.asarray(batch.target_extent, f32),
        target_valid=jnp.asarray(batch.target_valid, bool),
        grid_origin=jnp.asarray(batch.grid_origin, f32),
        start_mask=jnp.asarray(batch.start_mask, bool),
        human_mask=jnp.asarray(human.human_mask(batch.navigable, batch.start_mask), bool),
        success_mask=jnp.asarray(batch.success_mask, bool),
        geodesic=jnp.asarray(batch.geodesic, f32),
        start_weight=jnp.asarray(batch.start_weight, f32),
        geom_instance=jnp.asarray(batch.geom_instance, i32))


def cell_centre(tables: SceneTables, scene, cell):
    """World xy of cell (i, j)."""
    ij = jnp.asarray(cell, jnp.float32)
    return tables.grid_origin[scene] + jnp.stack([ij[1], ij[0]]) * CELL_SIZE


def cell_of(tables: SceneTables, scene, xy):
    """The (i, j) of the cell holding ``xy`` (clipped to the grid)."""
    gh, gw = tables.start_mask.shape[1:]
    rel = (xy - tables.grid_origin[scene]) / CELL_SIZE
    j = jnp.clip(jnp.round(rel[0]).astype(jnp.int32), 0, gw - 1)
    i = jnp.clip(jnp.round(rel[1]).astype(jnp.int32), 0, gh - 1)
    return i, j


def geodesic_at(tables: SceneTables, scene, instance, xy):
    """Geodesic metres to the instance's success cells from the cell holding ``xy``."""
    i, j = cell_of(tables, scene, xy)
    return tables.geodesic[scene, instance, i, j]


def _draw_cell(key, weight):
    """A random cell (i, j) of a bool[GH, GW] mask or float[GH, GW] weights (not all zero),
    each with probability proportional to its weight (one uniform number and a search in
    the running total)."""
    total = jnp.cumsum(weight.reshape(-1).astype(jnp.float32))
    u = jax.random.uniform(key, (), jnp.float32) * total[-1]
    idx = jnp.minimum(jnp.searchsorted(total, u, side="right"), total.shape[0] - 1)
    idx = jnp.where(weight.reshape(-1)[idx] > 0, idx, jnp.argmax(weight.reshape(-1) > 0))
    return jnp.stack([idx // weight.shape[1], idx % weight.shape[1]])


def _prefer(mask, fallback):
    return jnp.where(mask.any(), mask, fallback)


def sample_episode(key, tables: SceneTables, num_personas: int, scene=None) -> Episode:
    """A fresh random episode (on any scene, or on ``scene`` if given)."""
    k_scene, k_inst, k_start, k_head, k_human, k_yaw, k_pers, k_gest, k_gid = \
        jax.random.split(key, 9)
    num_scenes = tables.target_valid.shape[0]
    if scene is None:
        scene = jax.random.randint(k_scene, (), 0, num_scenes)
    scene = jnp.asarray(scene, jnp.int32)
    valid = tables.target_valid[scene]
    instance = jax.random.categorical(k_inst, jnp.where(valid, 0.0, -jnp.inf)).astype(jnp.int32)
    starts = tables.start_mask[scene]
    start_cell = _draw_cell(k_start, tables.start_weight[scene, instance])
    start_xy = cell_centre(tables, scene, start_cell)
    gh, gw = starts.shape
    ii, jj = jnp.meshgrid(jnp.arange(gh), jnp.arange(gw), indexing="ij")
    centres = tables.grid_origin[scene] + jnp.stack([jj, ii], -1) * CELL_SIZE
    far = jnp.linalg.norm(centres - start_xy, axis=-1) >= HUMAN_MIN_DISTANCE
    spots = tables.human_mask[scene]
    human_cell = _draw_cell(k_human, _prefer(spots & far, _prefer(starts & far, starts)))
    human_xy = cell_centre(tables, scene, human_cell)
    target_xy = tables.target_pos[scene, instance, :2]
    return Episode(
        scene=scene,
        instance=instance,
        category=tables.target_category[scene, instance],
        start_xy=start_xy.astype(jnp.float32),
        start_heading=jax.random.randint(k_head, (), 0, NUM_HEADINGS),
        shortest_path=tables.geodesic[scene, instance, start_cell[0], start_cell[1]],
        human_xy=human_xy.astype(jnp.float32),
        human_yaw=human.facing_yaw(k_yaw, human_xy, target_xy).astype(jnp.float32),
        persona=jax.random.randint(k_pers, (), 0, num_personas),
        gesture_key=_raw_key(k_gest),
        gesture_id=jax.random.randint(k_gid, (), 0, NUM_INTERVENTIONS))


def _raw_key(key):
    """uint32[2] key data of a (legacy or typed) PRNG key."""
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return jax.random.key_data(key)
    return key
