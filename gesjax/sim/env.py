"""``GesThorEnv``: the Ges-THOR environment core on MuJoCo MJX, in the gymnax-1.0 shape.

``reset(key) -> (obs, state)`` and ``step(key, state, action) -> (obs, state, reward,
terminated, truncated, info)`` are pure functions of one env (jax.vmap them, or use
``batch_reset`` / ``batch_step``, the ``wrappers.BatchedEnv`` around the core). Each env runs
on any scene of its split: the scene index in its state picks that scene's fields of the
stacked MJX model. ``transition`` is one step before any reset; ``step`` auto-resets
(``wrappers.auto_reset_step``): when an episode ends it samples a fresh episode from its key,
and ``info["final_obs"]`` and ``info["episode"]`` describe the finished one. Images come from
the env's ``renderer`` (``sim.renderer``), gestures from its ``gestures``
(``sim.gesture_obs``).

With ``EnvConfig.human = "articulated"`` the scenes load with the articulated human beside
the rigid figure (``human_body.attach_beside_rigid``; the files unchanged), and every pose of
a state puts it in ``human_muscles(state)``: frame ``t mod 100`` of the gesture its method
shows this step, as performed in the world (never mirrored: a flipped episode mirrors the
images, so the agent sees a mirrored human performing the mirrored gesture, which is the
gesture its observation carries), or the persona's rest pose while it shows none. The rigid
figure stays what the agent collides with and is hidden from the cameras.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gesjax.gestures import NUM_FRAMES, NUM_MUSCLES, load_personas, persona_at
from gesjax.gestures.calibration import persona_rest_pose
from gesjax.mjx_import import mjx
from gesjax.scenes import load_scenes
from gesjax.scenes.catalog import SUCCESS_DISTANCE
from gesjax.sim import episodes, flip, human, human_body, methods, metrics, physics, planar
from gesjax.sim.camera import camera_frame
from gesjax.sim.config import EnvConfig
from gesjax.sim.episodes import Episode
from gesjax.sim.gesture_obs import GestureObs
from gesjax.sim.human_posing import pose_at_step
from gesjax.sim.posing import ArticulatedPoser, GeomPoser
from gesjax.sim.raycast import Caster, SceneGeometry
from gesjax.sim.renderer import Renderer, View, make_renderer
from gesjax.sim.wrappers import BatchedEnv, auto_reset_step

STEP_PENALTY = 0.001
COLLISION_PENALTY = 0.005
FAILED_STOP_PENALTY = 0.01
SUCCESS_REWARD = 1.0
PARKED_BELOW_Z = -10.0          # unused geom slots are parked far below the floor
FOV_HALF_TAN = 1.0              # tan(45°): the 90° field of view, both axes (square image)
#: Where the success test looks at a target: its box centre and 8 points at 0.7 of its
#: half-extents (the scene builder's line-of-sight samples).
VISIBILITY_SAMPLES = np.array([[0, 0, 0]] + [[x, y, z] for x in (-0.7, 0.7) for y in (-0.7, 0.7)
                                             for z in (-0.7, 0.7)], np.float32)


class EnvState(NamedTuple):
    """One env between steps (small: the MJX data is rebuilt from it each step)."""

    xy: jnp.ndarray              # float32[2] agent position
    heading: jnp.ndarray         # int32 heading index (× 15°)
    t: jnp.ndarray               # int32 steps taken in this episode
    collision: jnp.ndarray       # float32 the last step's collision flag
    method: jnp.ndarray          # int32 gesture condition (methods.BASELINE ...), kept on auto-reset
    episode: Episode
    stats: metrics.EpisodeStats
    flipped: jnp.ndarray | None = None   # bool: the learner sees this episode mirrored
    # (``sim.flip``); None in an env that never flips, so its states keep their leaves


def load_env_scenes(cfg: EnvConfig, scenes_dir=None):
    """The SceneBatch an env of ``cfg`` runs on: its ``scene_names``, or its split and room
    type, loaded with its human (``human_body.scene_edit(cfg.human)``), from ``scenes_dir``
    (default: the committed scene set)."""
    where = {} if scenes_dir is None else {"scenes_dir": scenes_dir}
    edit = human_body.scene_edit(cfg.human)
    if cfg.scene_names:
        return load_scenes(None, names=list(cfg.scene_names), edit=edit, **where)
    return load_scenes(cfg.split, cfg.room_type, edit=edit, **where)


class GesThorEnv:
    """The environment of one ``EnvConfig``; ``scenes`` (a SceneBatch, loaded with the
    config's human: ``load_env_scenes``) and ``personas`` may be given instead of loading
    those of the config; ``renderer`` (a ``Renderer``, or a function of this env that makes
    one) instead of the config's (``make_renderer``), and ``poser`` (the same way) instead of
    the ``GeomPoser`` (``ArticulatedPoser`` for the articulated human, whose ``pose`` also
    takes ``muscles``) that poses the geoms of a state."""

    def __init__(self, cfg: EnvConfig, scenes=None, personas=None, renderer=None, poser=None):
        self.cfg = cfg
        #: True when the scenes carry the articulated human (``EnvConfig.human``).
        self.articulated = cfg.human == "articulated"
        if scenes is None:
            scenes = load_env_scenes(cfg)
        if human_body.carries_articulated_human(scenes.mj_model) != self.articulated:
            raise ValueError(f"GesThorEnv: EnvConfig.human is {cfg.human!r}, but the scenes given "
                             f"{'lack' if self.articulated else 'carry'} the articulated human; load "
                             "them with sim.env.load_env_scenes(cfg)")
        self.scenes = scenes
        self.personas = load_personas(cfg.personas_from) if personas is None else personas
        self.num_personas = int(jax.tree.leaves(self.personas)[0].shape[0])
        tuned = physics.tune_model(scenes.mj_model, cfg.physics_timestep, cfg.solver_iterations)
        self.mj_model = tuned
        self.model, self.in_axes = dataclasses.replace(scenes, mj_model=tuned).stacked_model()
        self.layout = physics.agent_layout(tuned, with_contacts=cfg.physics == "mjx")
        self.mocap = human.mocap_index(tuned)
        self.tables = episodes.scene_tables(scenes)
        self.data0 = mjx.make_data(tuned)
        #: Poses every geom of a state (``GeomPoser.pose``'s signature; the articulated
        #: human's ``ArticulatedPoser.pose`` also takes the muscle pose).
        default_poser = ArticulatedPoser if self.articulated else GeomPoser
        self.poser = (default_poser(tuned, scenes.geom_fields, self.layout, self.mocap)
                      if poser is None else poser(self) if callable(poser) else poser)
        if cfg.physics == "planar":
            self.footprints = planar.scene_footprints(tuned, scenes.geom_fields)
            self.human_shape = planar.human_shape(tuned)
        # The rigid figure of an articulated env is never seen: no caster tests it.
        hidden = list(human.rigid_geoms(tuned)) if self.articulated else []
        self.caster = Caster(tuned, exclude_geoms=[self.layout.geom] + hidden,
                             scene_geom_quat=scenes.geom_fields["geom_quat"],
                             fast_math=cfg.fast_math)
        self.plan = {k: jnp.asarray(v) for k, v in self.caster.plan(self._active_geoms()).items()}
        if renderer is None:
            renderer = make_renderer(cfg, self.caster, self.plan)
        #: Renders the images of views (``view``), one at a time and in batches.
        self.renderer: Renderer = renderer(self) if callable(renderer) else renderer
        self.method_id = cfg.method_id
        #: The gesture kinds an observation of this env's methods may carry
        #: (``methods.kinds_observed``: those of its methods that are not only seen), in order.
        self.kinds_shown = methods.kinds_observed(cfg.batch_method_ids)
        performed = methods.kinds_shown(cfg.batch_method_ids)
        self.recorded = (None if cfg.gesture_bank is None else
                         methods.load_bank_for(cfg.gesture_bank, performed))
        #: The gesture observations (``gesture_obs.GestureObs``), whose methods the env's
        #: gesture methods are.
        self.gestures = GestureObs(self.kinds_shown, self.personas, self.recorded)
        #: The gestures the articulated human performs (every kind its methods show, seen
        #: or also observed); None in an env of the rigid human.
        self.performed = (GestureObs(performed, self.personas, self.recorded)
                          if self.articulated else None)
        #: Whether some method of this env is only seen: observations then pass through
        #: ``methods.observed_spec``.
        self.hides_gestures = bool(methods.visual_methods(cfg.carried_methods))
        g = self.gestures
        self.episode_gestures, self.shown_choice, self.shown_gesture = (
            g.episode_gestures, g.shown_choice, g.shown_gesture)
        self.gesture, self.episode_inputs, self.input_choice = g.gesture, g.episode_inputs, g.input_choice
        self.expand_with, self.expand_obs = g.expand_with, g.expand_obs
        #: ``cfg.num_envs`` envs stepped together (``wrappers.BatchedEnv``), whose methods
        #: ``batch_reset``, ``batch_advance`` and ``batch_step`` are.
        self.batch = BatchedEnv(self, cfg.num_envs, cfg.final_obs_capacity, cfg.stop_capacity)
        self.batch_reset, self.batch_advance, self.batch_step = (
            self.batch.reset, self.batch.advance, self.batch.step)

    # -- scene pieces -------------------------------------------------------------------------

    def _active_geoms(self) -> np.ndarray:
        """bool[S, G]: geoms a scene can show (world geoms not parked below the floor)."""
        pos = np.asarray(self.scenes.geom_fields["geom_pos"])
        on_world = np.asarray(self.mj_model.geom_bodyid) == 0
        return ~(on_world[None] & (pos[..., 2] < PARKED_BELOW_Z))

    def scene_model(self, scene):
        """The MJX model of one scene (a traced index is fine)."""
        return physics.select_scene(self.model, self.in_axes, scene)

    def _data(self, state: EnvState):
        d = physics.set_pose(self.layout, self.data0, state.xy, state.heading)
        return human.place(d, self.mocap, state.episode.human_xy, state.episode.human_yaw)

    def _geom_poses(self, state: EnvState):
        """(geom_xpos [G, 3], geom_xmat [G, 9]) of every geom in ``state`` (agent and human
        placed, the articulated human posed by ``human_muscles``), as ``mjx.kinematics`` gives
        them (``GeomPoser``, ``ArticulatedPoser``)."""
        ep = state.episode
        posed = {"muscles": self.human_muscles(state)} if self.articulated else {}
        return self.poser.pose(ep.scene, state.xy, physics.heading_angle(state.heading),
                               ep.human_xy, ep.human_yaw, **posed)

    def _performed_spec(self, state: EnvState) -> dict:
        """The gesture spec of what the human performs in ``state`` (its method's kind this
        step, as the world shows it: unmirrored, never hidden)."""
        ep = state.episode
        return methods.gesture_spec(state.method, ep, self._target_pos(ep), state.xy,
                                    physics.heading_angle(state.heading))

    def human_muscles(self, state: EnvState) -> jnp.ndarray:
        """float32[95]: the muscle pose the articulated human holds in ``state``: frame
        ``human_posing.shown_frame(state.t)`` (t mod 100) of the episode's gesture its method
        shows this step, or, while it shows none (baseline always, intervention while the
        agent faces the target), the persona's rest pose, where its gestures start and end
        (``gestures.calibration.persona_rest_pose``)."""
        if self.performed is None:
            raise ValueError("human_muscles: this env shows the rigid human (EnvConfig.human)")
        rest = persona_rest_pose(persona_at(self.personas, state.episode.persona).rest_offset)
        if not self.performed.kinds_shown:
            return rest.astype(jnp.float32)
        spec = self._performed_spec(state)
        choice = self.performed.shown_choice(spec)
        clip = self.performed.episode_gestures(spec)[jnp.maximum(choice, 0)]
        return jnp.where(choice >= 0, pose_at_step(clip, state.t), rest).astype(jnp.float32)

    def _target_pos(self, episode: Episode):
        return self.tables.target_pos[episode.scene, episode.instance]

    # -- observations -------------------------------------------------------------------------

    def compact_obs(self, state: EnvState) -> dict:
        """The observation of ``state`` but its images: target, gesture spec (mirrored in a
        flipped episode; all zeros under a method only seen, ``methods.observed_spec``), human
        pose and the last collision."""
        ep = state.episode
        yaw = physics.heading_angle(state.heading)
        spec = self._performed_spec(state)
        if self.hides_gestures:
            spec = methods.observed_spec(spec, state.method)
        pose = human.pose_in_agent_frame(ep.human_xy, ep.human_yaw, state.xy, yaw)
        if state.flipped is not None:
            spec["mirrored"] = state.flipped
            pose = flip.human_pose(pose, state.flipped)
        return {
            "target": ep.category.astype(jnp.int32),
            "gesture_spec": spec,
            "human_pose": pose,
            "collision": jnp.asarray(state.collision, jnp.float32),
        }

    def view(self, state: EnvState) -> View:
        """What the camera sees in ``state``: its scene's posed geometry and row of the cast
        plan, and the camera pose (vmap it for a batch of states)."""
        scene = state.episode.scene
        m = self.scene_model(scene)
        xpos, xmat = self._geom_poses(state)
        geom = SceneGeometry(xpos=xpos, xmat=xmat, size=m.geom_size, rgba=m.geom_rgba)
        return View(geom=geom, plan={k: v[scene] for k, v in self.plan.items()}, x=state.xy[0],
                    y=state.xy[1], yaw=physics.heading_angle(state.heading), scene=scene)

    def images(self, state: EnvState) -> dict:
        """The images the learner sees in ``state`` (mirrored in a flipped episode)."""
        views = self.renderer.one(self.view(state))
        return views if state.flipped is None else flip.images(views, state.flipped)

    def batch_images(self, state: EnvState, few: bool = False) -> dict:
        """The images of a batch of states, as ``jax.vmap(observe)`` gives them (mirrored in
        flipped episodes); by the renderer's ``few`` for a small group (``few``), else its
        ``batch``."""
        views = jax.vmap(self.view)(state)
        images = (self.renderer.few if few else self.renderer.batch)(views)
        return images if state.flipped is None else jax.vmap(flip.images)(images, state.flipped)

    def batch_observe(self, state: EnvState) -> dict:
        """``observe`` over a batch of states (``batch_images`` for the images)."""
        return {**self.batch_images(state), **jax.vmap(self.compact_obs)(state)}

    def observe(self, state: EnvState) -> dict:
        """The observation of a state (docs/interfaces.md), gesture as its spec."""
        return {**self.images(state), **self.compact_obs(state)}

    def mean_shown_gesture(self, key, count: int = 256) -> jnp.ndarray:
        """float32[100, 95]: the mean gesture over ``count`` freshly sampled episodes (persona,
        target, gesture randomness) for each kind of gesture this env shows, every kind
        weighted alike (in an env that flips, half of them mirrored: the mean and its mirror
        image averaged); zeros when it shows none (baseline). What a policy with
        ``PolicyConfig.centre_gestures`` subtracts from shown gestures."""
        if count < 1:
            raise ValueError(f"mean_shown_gesture: count must be >= 1, got {count}")
        kinds = self.kinds_shown
        if not kinds:
            return jnp.zeros((NUM_FRAMES, NUM_MUSCLES), jnp.float32)

        def shown(ep, kind):
            spec = methods.gesture_spec(methods.BASELINE, ep, self._target_pos(ep), ep.start_xy,
                                        physics.heading_angle(ep.start_heading))
            return self.gestures.gesture({**spec, "kind": jnp.int32(kind),
                                          "visible": jnp.float32(1.0)})

        @jax.jit
        def mean(keys):
            eps = jax.vmap(self.sample_episode)(keys)
            return sum(jax.vmap(lambda ep: shown(ep, kind))(eps).mean(axis=0) for kind in kinds) / len(kinds)

        unflipped = mean(jax.random.split(key, count))
        return 0.5 * (unflipped + flip.gesture(unflipped, True)) if self.cfg.flip else unflipped

    # -- episodes -----------------------------------------------------------------------------

    def sample_episode(self, key) -> Episode:
        return episodes.sample_episode(key, self.tables, self.num_personas)

    def method_of(self, method=None):
        """int32 method id: ``method`` (a name, an id, or a traced id) or the config's."""
        if method is None:
            return jnp.asarray(self.method_id, jnp.int32)
        if isinstance(method, str):
            if method not in self.cfg.carried_methods:
                raise ValueError(f"method {method!r} is not among this env's methods "
                                 f"{self.cfg.carried_methods} (EnvConfig.batch_methods)")
            return jnp.asarray(methods.method_id(method), jnp.int32)
        if isinstance(method, (int, np.integer)):
            methods.method_of_id(method)
        return jnp.asarray(method, jnp.int32)

    def start_state(self, episode: Episode, method=None, flipped=False) -> EnvState:
        """The state at the start of ``episode`` under ``method`` (default: the config's),
        seen mirrored if ``flipped`` (a bool, may be traced) and the env flips
        (``cfg.flip``; otherwise ``flipped`` is ignored and the state's is None)."""
        return EnvState(xy=jnp.asarray(episode.start_xy, jnp.float32),
                        heading=jnp.asarray(episode.start_heading, jnp.int32),
                        t=jnp.zeros((), jnp.int32), collision=jnp.zeros((), jnp.float32),
                        method=self.method_of(method), episode=episode,
                        stats=metrics.start(episode.shortest_path),
                        flipped=jnp.asarray(flipped, bool) if self.cfg.flip else None)

    def start_sampled(self, key, method=None) -> EnvState:
        """The start of a fresh random episode sampled from ``key``, flipped with probability
        1/2 when the env flips (``flip.draw``: the episode is the same either way)."""
        return self.start_state(self.sample_episode(key), method,
                                flip.draw(key) if self.cfg.flip else False)

    def reset(self, key, method=None):
        """(obs, state) of a fresh random episode (under ``method``, default the config's)."""
        state = self.start_sampled(key, method)
        return self.observe(state), state

    def reset_to(self, episode: Episode, method=None, flipped=False):
        """(obs, state) at the start of a given (e.g. saved evaluation) episode, unflipped
        unless ``flipped`` (in an env that flips)."""
        state = self.start_state(episode, method, flipped)
        return self.observe(state), state

    # -- dynamics -----------------------------------------------------------------------------

    def target_visible(self, m, d, episode: Episode, xy, yaw):
        """True if the episode's target instance is within 1.5 m (horizontally, to its box
        footprint) and one of its sample points is in the 90° view with a clear ray."""
        centre, half = self._target_pos(episode), self.tables.target_extent[episode.scene,
                                                                            episode.instance]
        gap = jnp.maximum(jnp.abs(xy - centre[:2]) - half[:2], 0.0)
        near = jnp.linalg.norm(gap) <= SUCCESS_DISTANCE
        frame = camera_frame(xy[0], xy[1], yaw)
        points = centre + jnp.asarray(VISIBILITY_SAMPLES) * half
        vecs = points - frame.origin
        ahead = vecs @ frame.forward
        in_view = ((ahead > 0) & (jnp.abs(vecs @ frame.right) <= FOV_HALF_TAN * ahead)
                   & (jnp.abs(vecs @ frame.up) <= FOV_HALF_TAN * ahead))
        _, gid = jax.vmap(lambda v: mjx.ray(m, d, frame.origin, v,
                                            bodyexclude=self.layout.body))(vecs)
        owner = self.tables.geom_instance[episode.scene, jnp.maximum(gid, 0)]
        seen = in_view & (gid >= 0) & (owner == episode.instance)
        return near & seen.any()

    def would_succeed(self, state: EnvState):
        """True if a Stop now would succeed (the success test at the current pose)."""
        m = self.scene_model(state.episode.scene)
        xpos, xmat = self._geom_poses(state)
        d = self.data0.replace(geom_xpos=xpos, geom_xmat=xmat.reshape(-1, 3, 3))
        return self.target_visible(m, d, state.episode, state.xy,
                                   physics.heading_angle(state.heading))

    def move(self, state: EnvState, action):
        """The agent's move under the learner's ``action`` (its turns swapped in a flipped
        episode): xy, heading, displacement, collided."""
        ep = state.episode
        if state.flipped is not None:
            action = flip.action(action, state.flipped)
        if self.cfg.physics == "planar":
            return planar.move(planar.select(self.footprints, ep.scene),
                               planar.human_disks(self.human_shape, ep.human_xy, ep.human_yaw),
                               state.xy, state.heading, action, self.cfg.physics_substeps)
        return physics.act(self.scene_model(ep.scene), self.layout, self._data(state),
                           state.heading, action, self.cfg.physics_substeps)

    @staticmethod
    def moved(state: EnvState, moved) -> EnvState:
        """``state`` with the agent at the end of its move."""
        return state._replace(xy=moved.xy, heading=moved.heading)

    def advance(self, state: EnvState, action, moved, succeeded):
        """The state after ``action`` (before any auto-reset), reward and episode flags, given
        the agent's move (``move``) and whether a Stop succeeds where it ends (the success
        test of ``moved``; any value where the action is not Stop)."""
        action = jnp.asarray(action, jnp.int32)
        stopped = action == physics.STOP
        succeeded = stopped & succeeded
        reward = (SUCCESS_REWARD * succeeded - STEP_PENALTY
                  - COLLISION_PENALTY * moved.collided
                  - FAILED_STOP_PENALTY * (stopped & ~succeeded)).astype(jnp.float32)
        t = state.t + 1
        terminated = succeeded
        truncated = (t >= self.cfg.max_steps) & ~terminated
        ep = state.episode
        geodesic_now = episodes.geodesic_at(self.tables, ep.scene, ep.instance, moved.xy)
        stats = metrics.update(state.stats, moved.displacement, moved.collided, stopped,
                               succeeded, geodesic_now)
        after = self.moved(state, moved)._replace(
            t=t, collision=moved.collided.astype(jnp.float32), stats=stats)
        return after, reward, terminated, truncated, succeeded

    def transition(self, state: EnvState, action):
        """One step of one env, before any auto-reset: (state, reward, terminated, truncated,
        succeeded)."""
        moved = self.move(state, action)
        return self.advance(state, action, moved, self.would_succeed(self.moved(state, moved)))

    def fresh(self, key, after: EnvState) -> EnvState:
        """The start of the next episode an env plays after ``after`` (same method)."""
        return self.start_sampled(key, after.method)

    def step(self, key, state: EnvState, action):
        """One env step with auto-reset (``wrappers.auto_reset_step``): (obs, state, reward,
        terminated, truncated, info)."""
        return auto_reset_step(self, key, state, action)
