"""``EnvConfig``: every flag of the Ges-THOR environment, validated on construction."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gesjax.scenes import ROOM_TYPES, SPLITS
from gesjax.sim import methods
from gesjax.sim.camera import MAX_RESOLUTION, MIN_RESOLUTION
from gesjax.sim.human_body import HUMANS
from gesjax.sim.methods import METHODS

PERSONA_SPLITS = ("train", "val", "test", "all")
#: Agent motion: MuJoCo MJX contact physics (the reference) or planar move-and-slide.
PHYSICS = ("mjx", "planar")
#: How batched images find their nearest hits (``EnvConfig.ray_kernel``).
RAY_KERNELS = ("xla", "pallas")


@dataclass(frozen=True)
class EnvConfig:
    """Flags of one environment (the same for every env of a batch)."""

    room_type: str = "kitchen"
    """One of ROOM_TYPES, or "all" for every room type at once."""
    split: str = "train"
    """Scene split: "train" (scenes 01-20), "val" (21-25) or "test" (26-30)."""
    method: str = "referencing"
    """Gesture condition: a registered method (``gesjax.sim.methods``; the paper's are baseline,
    referencing, intervention and referencing+intervention), the condition of episodes that
    ``reset`` starts without an explicit method."""
    batch_methods: tuple[str, ...] | None = None
    """Every method this env's states may carry, when one batch trains or evaluates several
    methods side by side (each env's method lives in its state; gestures are synthesized for
    all their kinds). None: just ``method``."""
    resolution: int = 64
    """Square image side in pixels (32 to 224)."""
    max_steps: int = 100
    """Steps before an episode is truncated."""
    num_envs: int = 1
    """Batch size of ``GesThorEnv.batch_reset`` / ``batch_step``."""
    physics: str = "planar"
    """Agent motion: "planar" (``gesjax.sim.planar``: MoveAhead as 2-D move-and-slide of the
    agent disk among the box footprints and the human, exact contacts, cheap) or "mjx"
    (MuJoCo MJX contact physics, the reference that tests/test_planar.py compares against;
    its contact pairs are the agent's nearest geoms by true distance, ``sim.mjx_contacts``)."""
    physics_substeps: int = 2
    """MJX steps that carry a MoveAhead (one more settles contacts); planar: its increments."""
    physics_timestep: float = 0.05
    """Seconds per MJX step."""
    solver_iterations: int = 4
    """Constraint solver (and line search) iterations per MJX step."""
    segmentation: bool = False
    """Also return ``obs["segmentation"]`` (geom id per pixel, -1 on a miss)."""
    persona_split: str | None = None
    """Which personas gesture (train/val/test/all); None: the scene split's."""
    scene_names: tuple[str, ...] | None = None
    """Explicit scenes (overrides split and room_type for loading), e.g. for tests."""
    gesture_bank: str | None = None
    """A recorded gesture bank (.npz, ``gesjax.gestures.load_bank``) shown instead of
    synthesized gestures, e.g. imported Ges-THOR recordings; None: synthesis."""
    fast_math: bool = True
    """Ray caster with hardware reciprocal square roots (errors ~1e-6 m)."""
    final_obs_capacity: int = 0
    """batch_step samples fresh episodes and renders info["final_obs"] images for at most this
    many finished envs at once (all of them, in more groups, when more finish together);
    0: num_envs // 32, at least 1 (episodes of 30 to 100 steps end 1-3% of envs a step)."""
    cull_fraction: float | None = None
    """Batched images are cast in strips of 8 columns, each against at most this fraction of
    its scene's geoms of each type that can show in it (``gesjax.sim.culling``; strips with
    more are cast again in full, so images are unchanged); 0: every pixel against every geom.
    None: the backend's at this resolution (``gesjax.machine.cull_fraction``)."""
    ray_kernel: str | None = None
    """How batched images find each pixel's nearest geom: "xla" (``Caster.nearest_keys``
    vmapped over the batch, strip-culled per ``cull_fraction``) or "pallas" (one kernel a batch,
    each tile of an image held on the chip while it loops over the image's geoms:
    ``gesjax.sim.ray_kernel``; interpreted, so slow, off a GPU; no strip culling). None: "xla"
    if ``cull_fraction`` asks for culling, else the backend's (``gesjax.machine.DEFAULTS``:
    "pallas" on a GPU). Images are the same either way."""
    stop_capacity: int = 0
    """batch_step runs the success test for at most this many stopping envs at once (all of
    them when more stop together); 0: 30% of num_envs, at least 1 (random actions stop 25%)."""
    flip: bool = False
    """Mirror each fresh episode left-right for the learner with probability 1/2
    (``gesjax.sim.flip``: images, turns, gesture and human pose), as the original trained;
    saved episodes (``reset_to``) start unflipped. For training envs only."""
    human: str = "rigid"
    """The human the camera sees: "rigid" (the scene file's standing figure of 12 geoms,
    moved as one body) or "articulated" (``sim.human_body``'s body tree attached to every
    scene when it loads, the files unchanged, and posed every step by frame ``t mod 100`` of
    the gesture it performs: ``sim.human_posing``). Either way the rigid figure is what the
    agent collides with. Methods that are only seen (``methods.Method.visual``) need
    "articulated"."""

    def __post_init__(self):
        if self.room_type != "all" and self.room_type not in ROOM_TYPES:
            raise ValueError(f"EnvConfig.room_type: unknown room type {self.room_type!r}; "
                             f"expected one of {ROOM_TYPES} or 'all'")
        if self.split not in SPLITS:
            raise ValueError(f"EnvConfig.split: unknown split {self.split!r}; "
                             f"expected one of {SPLITS}")
        if self.method not in METHODS:
            raise ValueError(f"EnvConfig.method: unknown method {self.method!r}; "
                             f"expected one of {METHODS}")
        if self.batch_methods is not None:
            if isinstance(self.batch_methods, str) or not len(self.batch_methods):
                raise ValueError("EnvConfig.batch_methods must be a non-empty tuple of methods or None")
            unknown = [m for m in self.batch_methods if m not in METHODS]
            if unknown:
                raise ValueError(f"EnvConfig.batch_methods: unknown method(s) {unknown}; "
                                 f"expected some of {METHODS}")
            if self.method not in self.batch_methods:
                raise ValueError(f"EnvConfig.batch_methods {tuple(self.batch_methods)} must include "
                                 f"method {self.method!r}")
            object.__setattr__(self, "batch_methods", tuple(self.batch_methods))
        if self.human not in HUMANS:
            raise ValueError(f"EnvConfig.human: unknown human {self.human!r}; expected one of {HUMANS}")
        seen = methods.visual_methods(self.carried_methods)
        if seen and self.human != "articulated":
            raise ValueError(f"EnvConfig: method {seen[0]!r} shows its gesture only through the "
                             f"articulated human; set human='articulated' (got {self.human!r})")
        if self.physics not in PHYSICS:
            raise ValueError(f"EnvConfig.physics: unknown physics {self.physics!r}; "
                             f"expected one of {PHYSICS}")
        _check_int("resolution", self.resolution, MIN_RESOLUTION, MAX_RESOLUTION)
        _check_int("max_steps", self.max_steps, 1, None)
        _check_int("num_envs", self.num_envs, 1, None)
        _check_int("physics_substeps", self.physics_substeps, 1, None)
        _check_int("solver_iterations", self.solver_iterations, 1, None)
        _check_int("final_obs_capacity", self.final_obs_capacity, 0, None)
        _check_int("stop_capacity", self.stop_capacity, 0, None)
        if not isinstance(self.flip, bool):
            raise TypeError(f"EnvConfig.flip must be a bool, got {type(self.flip).__name__}")
        if self.cull_fraction is not None and not (
                isinstance(self.cull_fraction, (int, float)) and 0 <= self.cull_fraction <= 1):
            raise ValueError(f"EnvConfig.cull_fraction must be in [0, 1], "
                             f"got {self.cull_fraction!r}")
        if self.ray_kernel is not None and self.ray_kernel not in RAY_KERNELS:
            raise ValueError(f"EnvConfig.ray_kernel: unknown ray kernel {self.ray_kernel!r}; "
                             f"expected one of {RAY_KERNELS} or None")
        if self.ray_kernel == "pallas" and self.cull_fraction:
            raise ValueError(f"EnvConfig.cull_fraction {self.cull_fraction!r} needs ray_kernel "
                             "'xla' (the pallas kernel casts every pixel against every geom)")
        if not (isinstance(self.physics_timestep, (int, float)) and self.physics_timestep > 0):
            raise ValueError(f"EnvConfig.physics_timestep must be > 0, "
                             f"got {self.physics_timestep!r}")
        if self.persona_split is not None and self.persona_split not in PERSONA_SPLITS:
            raise ValueError(f"EnvConfig.persona_split: unknown persona split "
                             f"{self.persona_split!r}; expected one of {PERSONA_SPLITS} or None")
        if self.gesture_bank is not None and not Path(self.gesture_bank).is_file():
            raise ValueError(f"EnvConfig.gesture_bank: no such file {self.gesture_bank!r}")
        if self.scene_names is not None:
            if isinstance(self.scene_names, str) or not len(self.scene_names):
                raise ValueError("EnvConfig.scene_names must be a non-empty tuple of names")
            object.__setattr__(self, "scene_names", tuple(self.scene_names))

    @property
    def method_id(self) -> int:
        return methods.method_id(self.method)

    @property
    def carried_methods(self) -> tuple[str, ...]:
        """Every method this env's states may carry: ``batch_methods``, or just ``method``."""
        return self.batch_methods or (self.method,)

    @property
    def batch_method_ids(self) -> tuple[int, ...]:
        """Ids of ``carried_methods``."""
        return tuple(methods.method_id(m) for m in self.carried_methods)

    @property
    def personas_from(self) -> str:
        """The persona split in use."""
        return self.persona_split or self.split


def _check_int(name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"EnvConfig.{name} must be an int, got {type(value).__name__}")
    if value < lo or (hi is not None and value > hi):
        bound = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ValueError(f"EnvConfig.{name} must be {bound}, got {value}")
