"""Command line: ``python -m gesjax.scenes build [--out DIR] [--seed S]`` and
``python -m gesjax.scenes show NAME --out FILE.png``."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .. import SCENES_DIR


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m gesjax.scenes")
    sub = p.add_subparsers(dest="cmd", required=True)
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
    args = p.parse_args(argv)
    from .build import BuildError
    from .generator import GenerationError
    from .loader import SceneError
    try:
        if args.cmd == "build":
            from .build import build_all
            if args.jobs < 1:
                raise BuildError(f"--jobs must be >= 1, got {args.jobs}")
            t = time.perf_counter()
            m = build_all(args.out, args.seed, verbose=not args.quiet, force=args.force,
                          jobs=args.jobs)
            print(f"wrote {len(m['scenes'])} scenes to {args.out} in "
                  f"{time.perf_counter() - t:.1f} s")
            return 0
        if args.cmd == "stats":
            return _stats(args)
        if args.cmd == "navigate":
            from .loader import write_sidecars
            print(f"wrote {write_sidecars(args.scenes_dir)} navigation sidecars in "
                  f"{args.scenes_dir}")
            return 0
        from .show import draw_scene
        draw_scene(args.name, args.out, args.scenes_dir)
    except (BuildError, GenerationError, SceneError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e.filename or args.out}: {e.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}")
    return 0


def _stats(args) -> int:
    from .build import BuildError
    from .stats import scene_set_summary, summary_markdown
    episodes = args.episodes or [None] * len(args.scenes_dirs)
    if len(episodes) != len(args.scenes_dirs):
        raise BuildError(f"--episodes: {len(episodes)} sets for {len(args.scenes_dirs)} "
                         "--scenes-dirs (one each, or none)")
    summaries = {str(d): scene_set_summary(d, e) for d, e in zip(args.scenes_dirs, episodes)}
    text = summary_markdown(summaries)
    if args.out is None:
        print(text, end="")
        return 0
    from gesjax.runs import write_text_atomic
    write_text_atomic(args.out, text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
