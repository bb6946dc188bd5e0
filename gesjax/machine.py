"""The machine-dependent defaults, in one table keyed by JAX backend.

Every setting that a flag leaves to the machine (``None`` or ``auto``) is read from
``DEFAULTS`` here: the ray caster, strip culler and Pallas kernel choice of the env, the
caster's unroll, the CNN's strided-layer implementation and the training run's sizes. The env,
``gesjax.train`` and the benchmarks all resolve through ``ray_setup`` and ``default``, so a
benchmark's default row runs what training runs with the same flags. The measurements behind
each value are kept in ``benchmarks/results/``.
"""

from __future__ import annotations

import jax

#: backend -> setting -> value. ``cull_fraction`` maps the lowest resolution of each band to
#: the strip-cull fraction of the XLA caster there (0: no culling).
DEFAULTS = {
    "cpu": {
        "ray_kernel": "xla",                  # the Pallas kernel only runs interpreted off a GPU
        "sharded_ray_kernel": "xla",
        "cull_fraction": {0: 0.5},
        "caster_unroll": 0,                   # one fused min-reduction per group: fastest compile
        "cnn_impl": "direct",                 # space-to-depth's longer compile is not earned back
        "total_steps": 6_144, "num_envs": 16, "num_steps": 32, "resolution": 32,
        "gru_size": 128, "updates_per_chunk": 2, "eval_episodes_per_scene": 4,
    },
    "gpu": {
        "ray_kernel": "pallas",
        # The kernel is one custom call, which a program sharded by envs cannot split.
        "sharded_ray_kernel": "xla",
        "cull_fraction": {0: 0.0, 224: 0.35},
        "caster_unroll": 16,
        "cnn_impl": "space_to_depth",
        "total_steps": 10_000_000, "num_envs": 1024, "num_steps": 128, "resolution": 64,
        "gru_size": 512, "updates_per_chunk": 4, "eval_episodes_per_scene": 250,
    },
}
#: Backends without a row of their own: any other accelerator culls as a GPU does and
#: otherwise runs as the CPU does.
DEFAULTS["tpu"] = {**DEFAULTS["cpu"], "cull_fraction": DEFAULTS["gpu"]["cull_fraction"]}
#: The fields of ``gesjax.experiment.TrainConfig`` that ``None`` leaves to the machine.
TRAINING_SIZES = ("total_steps", "num_envs", "num_steps", "resolution", "gru_size",
                  "updates_per_chunk", "eval_episodes_per_scene")


def row(backend: str | None = None) -> dict:
    """The defaults of ``backend`` (default: JAX's default backend)."""
    backend = jax.default_backend() if backend is None else backend
    return DEFAULTS.get(backend, DEFAULTS["tpu"])


def default(name: str, backend: str | None = None):
    """One default of the table, for ``backend`` (default: JAX's default backend)."""
    return row(backend)[name]


def cull_fraction(resolution: int, backend: str | None = None) -> float:
    """The XLA caster's strip-cull fraction at this resolution (``EnvConfig.cull_fraction``
    None)."""
    bands = default("cull_fraction", backend)
    return bands[max(lo for lo in bands if lo <= resolution)]


def ray_kernel_of(ray_kernel: str | None, fraction: float | None) -> str:
    """The ray kernel batched images are cast with for these ``EnvConfig`` fields: the one
    named, else "xla" where a cull fraction asks for culling (only the XLA caster culls), else
    the backend's."""
    return ray_kernel or ("xla" if fraction else default("ray_kernel"))


def ray_setup(resolution: int, ray_kernel: str | None = None,
              fraction: float | None = None) -> tuple[str, float]:
    """(ray kernel, cull fraction) of batched images for these ``EnvConfig`` fields
    (``ray_kernel_of``): the Pallas kernel never culls; the XLA caster culls by ``fraction``,
    or by the table's at this resolution when None."""
    kernel = ray_kernel_of(ray_kernel, fraction)
    if kernel == "pallas":
        return kernel, 0.0
    return kernel, cull_fraction(resolution) if fraction is None else float(fraction)
