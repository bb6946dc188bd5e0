"""Command line: ``python -m gesjax.gestures {import-gesthor,show,build-personas,build-bank} ...``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from gesjax import errors
from gesjax.errors import UserError


def _import(args):
    from gesjax.gestures.gesthor_io import import_gesthor, save_bank
    from gesjax.staging import check_target
    check_target(args.out.parent, "--out")
    bank = import_gesthor(args.directory)
    save_bank(bank, args.out)
    print(f"{args.out}: {len(bank.clips)} clip(s) from {args.directory}")


def _check_index(flag: str, value: int, count: int, what: str) -> None:
    """JAX clamps an index out of range instead of failing, so the CLI checks it."""
    if not 0 <= value < count:
        raise UserError(f"{flag} {value}: out of range, {what} (0..{count - 1})")


def _show(args):
    import jax
    from gesjax.gestures import gesthor_io, personas, render
    from gesjax.gestures.interventions import INTERVENTION_NAMES, intervention
    from gesjax.gestures.referencing import reference
    if args.kind == "bank":
        bank = gesthor_io.load_bank(args.bank)
        _check_index("--index", args.index, len(bank.clips), f"{args.bank} holds {len(bank.clips)} clip(s)")
        g, target = bank.clips[args.index], bank.target_in_human[args.index]
        title = f"{args.bank} clip {args.index} ({bank.source[args.index]}), target {np.round(target, 2)}"
        target = None if np.isnan(target).any() else target
    else:
        split = personas.load_personas(args.split)
        count = len(split.accuracy_deg)
        _check_index("--persona", args.persona, count, f"the {args.split} split has {count} personas")
        p = personas.persona_at(split, args.persona)
        key = jax.random.key(args.seed)
        if args.kind == "reference":
            target = np.array(args.target, np.float32)
            if not np.isfinite(target).all():
                raise UserError(f"--target {' '.join(map(str, args.target))}: must be finite (metres)")
            g = reference(key, p, target)
            title = (f"reference: {args.split} persona {args.persona}, target "
                     f"({', '.join(f'{v:.2f}' for v in target)}) m")
        else:
            target = None
            _check_index("--gesture", args.gesture, len(INTERVENTION_NAMES),
                         f"intervention gestures are {', '.join(INTERVENTION_NAMES)}")
            g = intervention(key, p, args.gesture)
            name = INTERVENTION_NAMES[args.gesture]
            title = f"intervention {args.gesture} ({name}): {args.split} persona {args.persona}"
    render.render_gesture(np.asarray(g), args.out, title=title, target=target)
    print(f"wrote {args.out}")


def _build_personas(args):
    from gesjax.gestures.personas import save_personas
    save_personas(args.out)
    print(f"wrote {args.out}")


def _build_bank(args):
    from gesjax.gestures.bank import build_intervention_bank
    from gesjax.gestures.gesthor_io import save_bank
    bank = build_intervention_bank()
    save_bank(bank, args.out)
    print(f"wrote {args.out}: {len(bank.clips)} clips")


def main(argv=None) -> int:
    from gesjax import GESTURES_DIR
    from gesjax.gestures.personas import SPLIT_SIZES
    parser = errors.ArgumentParser(prog="python -m gesjax.gestures", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("import-gesthor", help="motion CSV + episode JSON files -> a bank npz")
    p.add_argument("directory", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(run=_import)
    p = sub.add_parser("show", help="render a gesture as a stick-figure strip + muscle curves PNG")
    p.add_argument("kind", choices=("reference", "intervention", "bank"))
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--split", default="train", choices=(*SPLIT_SIZES, "all"), help="persona split")
    p.add_argument("--persona", type=int, default=0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--target", type=float, nargs=3, default=(3.0, 1.5, 1.0),
                   metavar=("X", "Y", "Z"), help="target in the human frame (m)")
    p.add_argument("--gesture", type=int, default=1, help="intervention id 0..9")
    p.add_argument("--bank", type=Path, default=GESTURES_DIR / "gesthor_sample.npz")
    p.add_argument("--index", type=int, default=0)
    p.set_defaults(run=_show)
    p = sub.add_parser("build-personas", help="rewrite the deterministic persona table")
    p.add_argument("--out", type=Path, default=GESTURES_DIR / "personas.npz")
    p.set_defaults(run=_build_personas)
    p = sub.add_parser("build-bank", help="rewrite the intervention clip bank")
    p.add_argument("--out", type=Path, default=GESTURES_DIR / "intervention_bank.npz")
    p.set_defaults(run=_build_bank)
    args = parser.parse_args(argv)
    args.run(args)
    return 0


if __name__ == "__main__":
    sys.exit(errors.run(main))
