"""Command line of the scene stage:

    python -m gesjax.scenes build [--out DIR] [--seed S] [--force] [--jobs N]
    python -m gesjax.scenes show NAME --out FILE.png [--scenes-dir DIR]
    python -m gesjax.scenes stats [--scenes-dirs DIR ...] [--episodes NPZ ...] [--out FILE.md]
    python -m gesjax.scenes navigate [--scenes-dir DIR]

Bad input (a scene error, a file that cannot be written) is one line ``error: ...`` and exit
status 2 (``gesjax.errors.run``).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .. import SCENES_DIR
from .errors import BuildError


def parser():
    from gesjax.errors import ArgumentParser

    p = ArgumentParser(prog="python -m gesjax.scenes")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=ArgumentParser)
    b = sub.add_parser("build", help="regenerate the scene MJCF files and manifest.json")
    b.add_argument("--out", type=Path, default=SCENES_DIR, help="output folder")
    b.add_argument("--seed", type=int, default=0, help="generator seed (0: the committed set)")
    b.add_argument("--force", action="store_true",
                   help="replace a scene set of another seed in --out")
    b.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="scenes generated at a time (worker processes)")
    b.add_argument("-q", "--quiet", action="store_true")
    v = sub.add_parser("navigate", help="write the navigation sidecars a scene set lacks")
    v.add_argument("--scenes-dir", type=Path, default=SCENES_DIR)
    st = sub.add_parser("stats", help="how scene sets read: colour-classifier accuracy, "
                        "clutter, start distances (markdown)")
    st.add_argument("--scenes-dirs", type=Path, nargs="+", default=[SCENES_DIR])
    st.add_argument("--episodes", type=Path, nargs="*", default=None,
                    help="a fixed episode set per scene set, for its start distances")
    st.add_argument("--out", type=Path, default=None, help="markdown file to write")
    s = sub.add_parser("show", help="draw a top-down map of one scene")
    s.add_argument("name", help="scene name, e.g. kitchen_03")
    s.add_argument("--out", type=Path, required=True, help="PNG file to write")
    s.add_argument("--scenes-dir", type=Path, default=SCENES_DIR)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return COMMANDS[args.cmd](args)
    except OSError as e:
        raise BuildError(f"{e.filename or getattr(args, 'out', '')}: {e.strerror}") from None


def _build(args) -> int:
    from .build import build_all
    if args.jobs < 1:
        raise BuildError(f"--jobs must be >= 1, got {args.jobs}")
    t = time.perf_counter()
    m = build_all(args.out, args.seed, verbose=not args.quiet, force=args.force, jobs=args.jobs)
    print(f"wrote {len(m['scenes'])} scenes to {args.out} in {time.perf_counter() - t:.1f} s")
    return 0


def _navigate(args) -> int:
    from .loader import write_sidecars
    print(f"wrote {write_sidecars(args.scenes_dir)} navigation sidecars in {args.scenes_dir}")
    return 0


def _show(args) -> int:
    from .show import draw_scene
    draw_scene(args.name, args.out, args.scenes_dir)
    print(f"wrote {args.out}")
    return 0


def _stats(args) -> int:
    from .stats import scene_set_summary, summary_markdown
    episodes = args.episodes or [None] * len(args.scenes_dirs)
    if len(episodes) != len(args.scenes_dirs):
        raise BuildError(f"--episodes: {len(episodes)} sets for {len(args.scenes_dirs)} "
                         "--scenes-dirs (one each, or none)")
    for path in episodes:
        if path is not None and not Path(path).is_file():
            raise BuildError(f"--episodes: {path}: no such episode set")
    summaries = {str(d): scene_set_summary(d, e) for d, e in zip(args.scenes_dirs, episodes)}
    text = summary_markdown(summaries)
    if args.out is None:
        print(text, end="")
        return 0
    from gesjax.files import write_text_atomic
    write_text_atomic(args.out, text)
    print(f"wrote {args.out}")
    return 0


COMMANDS = {"build": _build, "navigate": _navigate, "show": _show, "stats": _stats}


if __name__ == "__main__":
    from gesjax.errors import run
    sys.exit(run(main))
