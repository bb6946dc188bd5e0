"""Videos of a trained policy: episodes side by side, one row each, step by step.

Each row shows what the agent sees (RGB and depth), the top-down map with its path so far
(``plots.draw_room``; star: target, brown: the human), and the gesture the human shows at
that step as a stick figure (``gestures.render.draw_figure``), cycling through its clip.
A GIF needs only Pillow (matplotlib's own dependency); an mp4 needs the ``video`` extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import jax
import numpy as np

from gesjax.runs.policies import eval_episodes, load_run
from gesjax.analysis.plots import episode_marks, draw_room
from gesjax.analysis.trajectories import Trajectories, record_trajectories, render_frames
from gesjax.errors import UserError
from gesjax.gestures.render import draw_figure, skeleton_frames
from gesjax.scenes import CATEGORIES
from gesjax.sim import methods
from gesjax.sim.physics import ACTION_NAMES, heading_angle
from gesjax.sim.render import MAX_DEPTH

FORMATS = (".gif", ".mp4")
KIND_NAMES = {methods.NO_GESTURE: "no gesture", methods.POINTING: "pointing",
              methods.REJECTIVE: "rejective"}
#: Gesture clip frames advanced per env step in the stick-figure panel (a clip has 100).
CLIP_FRAMES_PER_STEP = 10
PANEL_INCHES = 1.6
#: Depth shown black (0 m) to white (this far and beyond): rooms are a few metres across.
DEPTH_SHOWN_M = 5.0


@dataclass
class EpisodeFrames:
    """What one row shows at each active step: images, path, the gesture kind and its clip."""

    rgb: np.ndarray           # [L, R, R, 3]
    depth: np.ndarray         # [L, R, R, 1]
    xy: np.ndarray            # [L, 2]
    yaw: np.ndarray           # [L]
    action: np.ndarray        # [L]
    kind: np.ndarray          # [L] methods.NO_GESTURE / POINTING / REJECTIVE
    joints: dict              # kind -> skeleton_frames of the episode's clip of that kind
    success: bool


def episode_frames(env, traj: Trajectories, i: int) -> EpisodeFrames:
    """The rows' content of episode ``i`` of ``traj`` (recorded by ``record_trajectories``)."""
    n = int(traj.length[i])
    rgb, depth = render_frames(env, traj, i)
    ep = traj.episode(i)
    spec = methods.gesture_spec(env.method_id, ep, env.tables.target_pos[ep.scene, ep.instance],
                                ep.start_xy, heading_angle(ep.start_heading))
    clips = np.asarray(jax.jit(env.episode_gestures)(spec))
    kind = np.where(traj.steps["gesture_visible"][i, :n] > 0, traj.steps["gesture_kind"][i, :n],
                    methods.NO_GESTURE)
    joints = {k: skeleton_frames(clips[env.kinds_shown.index(k)]) for k in set(kind.tolist())
              if k != methods.NO_GESTURE}
    return EpisodeFrames(rgb=rgb, depth=depth, xy=traj.steps["xy"][i, :n], yaw=traj.yaw[i, :n],
                         action=traj.steps["action"][i, :n], kind=kind, joints=joints,
                         success=bool(traj.metrics["success"][i]))


class _Row:
    """The four panels of one episode, updated in place frame by frame."""

    def __init__(self, axes, scenes, episode, frames: EpisodeFrames, name: str):
        self.f, self.ax_gesture = frames, axes[3]
        self.rgb = axes[0].imshow(frames.rgb[0], interpolation="nearest")
        self.depth = axes[1].imshow(frames.depth[0, ..., 0], cmap="gray", vmin=0,
                                    vmax=DEPTH_SHOWN_M / MAX_DEPTH, interpolation="nearest")
        axes[0].set_ylabel(name, fontsize=7)
        axes[1].set_title(f"depth, 0-{DEPTH_SHOWN_M:g} m", fontsize=7)
        axes[2].set_title("map: path so far", fontsize=7)
        draw_room(axes[2], scenes, int(episode.scene))
        episode_marks(axes[2], scenes, episode)
        (self.path,) = axes[2].plot([], [], "-", color="tab:blue", lw=1.5, zorder=4)
        (self.agent,) = axes[2].plot([], [], "o", color="tab:blue", ms=5, mec="black", zorder=5)
        self.facing = None
        self.ax_map, self.ax_view = axes[2], axes[0]
        for ax in axes[:2]:
            ax.set_xticks([])
            ax.set_yticks([])

    def show(self, t: int) -> None:
        """Step ``t`` (the last one, with the outcome, once the episode has ended)."""
        f = self.f
        s = min(t, len(f.xy) - 1)
        self.rgb.set_data(f.rgb[s])
        self.depth.set_data(f.depth[s, ..., 0])
        self.path.set_data(f.xy[:s + 1, 0], f.xy[:s + 1, 1])
        self.agent.set_data(f.xy[s:s + 1, 0], f.xy[s:s + 1, 1])
        if self.facing is not None:
            self.facing.remove()
        self.facing = self.ax_map.arrow(f.xy[s, 0], f.xy[s, 1], 0.3 * np.cos(f.yaw[s]), 0.3 * np.sin(f.yaw[s]),
                                        width=0.03, color="tab:blue", zorder=5)
        ended = t >= len(f.xy) - 1
        status = ("success" if f.success else "failed") if ended else ACTION_NAMES[int(f.action[s])]
        self.ax_view.set_title(f"RGB, step {s + 1}: {status}", fontsize=7)
        ax = self.ax_gesture
        ax.cla()
        ax.set_xlim(-0.8, 0.8)
        ax.set_ylim(-0.1, 2.0)
        ax.set_aspect("equal")
        ax.axis("off")
        kind = int(f.kind[s])
        ax.set_title(f"gesture: {KIND_NAMES[kind]}", fontsize=7)
        if kind != methods.NO_GESTURE:
            draw_figure(ax, f.joints[kind], (s * CLIP_FRAMES_PER_STEP) % len(f.joints[kind]["head"]), 0.0)


def compose(scenes, traj: Trajectories, rows: list[EpisodeFrames], title: str,
            max_frames: int | None = None, dpi: int = 80) -> list[np.ndarray]:
    """uint8 RGB frames [H, W, 3], one per step until the longest episode ends (at most
    ``max_frames``); an ended episode holds its last step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 4, figsize=(4 * PANEL_INCHES, len(rows) * PANEL_INCHES + 0.3),
                             squeeze=False, dpi=dpi)
    drawn = [_Row(axes[r], scenes, traj.episode(r), f,
                  f"{scenes.names[int(traj.episode(r).scene)]}: {CATEGORIES[int(traj.episode(r).category)]}")
             for r, f in enumerate(rows)]
    fig.suptitle(title, fontsize=8, y=0.995)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.01, top=1 - 0.5 / fig.get_figheight(),
                        wspace=0.08, hspace=0.3)
    count = max(len(f.xy) for f in rows)
    count = count if max_frames is None else min(count, max_frames)
    frames = []
    for t in range(count):
        for row in drawn:
            row.show(t)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames


def write_video(frames: list[np.ndarray], out: Path, fps: float) -> Path:
    """``frames`` as a GIF (Pillow, looping) or an mp4 (imageio with ffmpeg), by suffix."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT) for f in frames]
        images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0,
                       optimize=True)
        return out
    try:
        import imageio.v3 as iio
        import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary imageio writes mp4 with)
    except ImportError:
        raise UserError(f'--out {out}: an mp4 needs imageio with ffmpeg: pip install "gesjax[video]" '
                        "(or write a .gif)") from None
    iio.imwrite(out, np.stack(frames), fps=fps, codec="libx264", macro_block_size=1)
    return out


def render_video(run_dir, out, episodes: int = 4, split: str = "test", seed: int = 0, fps: float = 4.0,
                 max_frames: int | None = None) -> Path:
    """Runs the policy of ``run_dir`` on the first saved episode of each of the first
    ``episodes`` scenes of ``split`` and writes their video to ``out`` (.gif or .mp4)."""
    if Path(out).suffix not in FORMATS:
        raise UserError(f"--out {out}: expected a file ending in {' or '.join(FORMATS)}")
    if episodes < 1 or not fps > 0 or (max_frames is not None and max_frames < 1):
        raise UserError(f"--episodes and --max-frames must be >= 1 and --fps > 0, got {episodes}, "
                        f"{max_frames} and {fps}")
    run = load_run(run_dir, split)
    chosen = eval_episodes(run.env, 1)
    available = int(np.shape(chosen.scene)[0])
    if episodes > available:
        raise UserError(f"--episodes {episodes}: the {split} split has {available} scenes, one episode each")
    chosen = jax.tree.map(lambda x: x[:episodes], chosen)
    traj = record_trajectories(run.env, run.policy, run.params, chosen, seed=seed, batch_size=episodes)
    rows = [episode_frames(run.env, traj, i) for i in range(episodes)]
    title = f"{run.cfg.method} agent, {run.cfg.room_type} {split} scenes ({Path(run_dir)})"
    return write_video(compose(run.env.scenes, traj, rows, title, max_frames), out, fps)
