"""Fixed evaluation episode sets: 250 episodes per scene for val and test (and a train
sample), deterministic from a seed, saved as small npz files under ``episodes/`` so that every
method meets identical episodes.

A set stores each episode's scene by name, so it replays on any SceneBatch holding those
scenes (``load_eval_set`` maps names to the batch's indices). Persona indices refer to the
personas of the set's split (``load_personas(split)``).
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from gesjax import REPO_ROOT
from gesjax.files import write_npz_atomic
from gesjax.sim import episodes
from gesjax.sim.episodes import Episode
from gesjax.sim.human_body import attached_geoms

EPISODES_DIR = REPO_ROOT / "episodes"
EPISODES_PER_SCENE = {"train": 25, "val": 250, "test": 250}
SEEDS = {"train": 1001, "val": 2002, "test": 3003}


def generate(scenes, num_personas: int, per_scene: int, seed: int) -> Episode:
    """``per_scene`` episodes for every scene of a SceneBatch (numpy, scene-major order)."""
    tables = episodes.scene_tables(scenes)

    @jax.jit
    def for_scene(scene, key):
        keys = jax.random.split(key, per_scene)
        return jax.vmap(lambda k: episodes.sample_episode(k, tables, num_personas, scene))(keys)

    root = jax.random.PRNGKey(seed)
    parts = [for_scene(jnp.int32(s), jax.random.fold_in(root, s)) for s in range(len(scenes.names))]
    return jax.tree.map(lambda *x: np.concatenate([np.asarray(a) for a in x]), *parts)


def scene_fingerprints(scenes) -> np.ndarray:
    """A short hash per scene of what an episode depends on (targets, start cells, the scene
    file's geoms), so a set saved against other scene files is refused instead of replayed
    wrongly. The same scene gives the same fingerprint in any batch (padding excluded), with
    the rigid or the articulated human (whose geoms loading adds are left out)."""
    import hashlib

    out = []
    files = ~np.isin(np.arange(scenes.mj_model.ngeom), attached_geoms(scenes.mj_model))
    for s in range(len(scenes.names)):
        h = hashlib.sha1()
        # Only what does not depend on the batch's padding (I instances, GH x GW cells), so
        # one scene has one fingerprint in every batch that holds it.
        valid = np.asarray(scenes.target_valid[s], bool)
        for a in (np.asarray(scenes.target_pos[s])[valid], np.argwhere(scenes.start_mask[s]),
                  scenes.grid_origin[s], scenes.geom_fields["geom_pos"][s][files]):
            h.update(np.ascontiguousarray(np.round(np.asarray(a, np.float64), 5)).tobytes())
        out.append(h.hexdigest()[:16])
    return np.asarray(out)


def path_for(split: str, directory: Path = EPISODES_DIR) -> Path:
    return Path(directory) / f"{split}.npz"


def save(path, episode_set: Episode, scenes) -> None:
    """Writes a set generated on ``scenes`` (a SceneBatch) with its scenes' names and
    fingerprints (the scene field indexes those names), atomically: a failed save leaves the
    old set."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = {f: np.asarray(getattr(episode_set, f)) for f in Episode._fields}
    write_npz_atomic(path, {"scene_names": np.asarray(scenes.names, dtype=str),
                            "scene_fingerprints": scene_fingerprints(scenes), **fields})


def load_eval_set(path, scenes) -> Episode:
    """The episodes of a saved set whose scenes are in ``scenes`` (a SceneBatch), with the
    scene field remapped to that batch's indices (jnp arrays, leading axis N)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no episode set (python -m gesjax.sim.eval_sets)")
    with np.load(path, allow_pickle=False) as data:
        missing = [f for f in Episode._fields if f not in data.files]
        if missing:
            raise ValueError(f"{path}: missing field(s) {missing}")
        saved_names = data["scene_names"].astype(str)
        saved_prints = dict(zip(saved_names, data["scene_fingerprints"].astype(str)))
        fields = {f: data[f] for f in Episode._fields}
    index = {name: i for i, name in enumerate(scenes.names)}
    current = dict(zip(scenes.names, scene_fingerprints(scenes)))
    stale = [n for n in scenes.names if n in saved_prints and saved_prints[n] != current[n]]
    if stale:
        raise ValueError(f"{path}: saved for other versions of scenes {stale}; regenerate it "
                         f"(python -m gesjax.sim.eval_sets)")
    names = saved_names[fields["scene"]]
    keep = np.array([n in index for n in names])
    if not keep.any():
        raise ValueError(f"{path}: none of its scenes are in the batch {scenes.names}")
    fields = {f: v[keep] for f, v in fields.items()}
    fields["scene"] = np.array([index[n] for n in names[keep]], np.int32)
    return Episode(**{f: jnp.asarray(v) for f, v in fields.items()})


def build(split: str, directory: Path = EPISODES_DIR, per_scene: int | None = None,
          seed: int | None = None) -> Path:
    """Generates and saves the set of one split over every room type."""
    from gesjax.gestures import load_personas
    from gesjax.scenes import load_scenes

    scenes = load_scenes(split, "all")
    num_personas = int(jax.tree.leaves(load_personas(split))[0].shape[0])
    episode_set = generate(scenes, num_personas, per_scene or EPISODES_PER_SCENE[split],
                           SEEDS[split] if seed is None else seed)
    path = path_for(split, directory)
    save(path, episode_set, scenes)
    return path


if __name__ == "__main__":
    for split in ("val", "test", "train"):
        print(build(split))
