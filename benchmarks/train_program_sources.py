"""Where the training chunk program's ops come from: the equations of its jaxpr (the bodies of
scans, while loops, conds and custom gradients included) grouped by the gesjax source file, or
file and function, that emitted them. Each distinct sub-jaxpr counts once: a jitted function
traced twice with the same shapes counts once here, though XLA inlines it at both calls.

The chunk program is what every training run compiles (and the CPU tests compile again and
again), and its size drives its compile time. This tells which module a cut would pay off in.

    python benchmarks/train_program_sources.py --method referencing --by function --top 25
"""

import collections
import sys
from pathlib import Path

import jax
from jax.extend import core as jex_core

import gesjax
from gesjax import errors, flags
from gesjax.files import write_text_atomic
from train_program_size import add_program_args, program_trainer

PACKAGE = Path(gesjax.__file__).resolve().parent  # where this process imports gesjax from


def _sub_jaxprs(eqn):
    """The jaxprs inside an equation's parameters (scan/while/cond bodies, pjit, custom rules)."""
    for value in eqn.params.values():
        for item in value if isinstance(value, (tuple, list)) else (value,):
            if isinstance(item, jex_core.ClosedJaxpr):
                yield item.jaxpr
            elif isinstance(item, jex_core.Jaxpr):
                yield item


def _origin(eqn, by: str) -> str:
    """The innermost gesjax frame of an equation's traceback: 'sim/env.py' or
    'sim/env.py:step' (by function); '(jax)' when no gesjax frame made it."""
    tb = eqn.source_info.traceback
    for frame in (tb.frames if tb is not None else ()):
        path = Path(frame.file_name)
        if PACKAGE in path.parents:
            name = str(path.relative_to(PACKAGE))
            return f"{name}:{frame.function_name}" if by == "function" else name
    return "(jax)"


def count_sources(jaxpr, by: str = "file") -> collections.Counter:
    """Equations of ``jaxpr`` and every sub-jaxpr (each distinct one once) by origin; the
    equations that only hold sub-programs (pjit, scan, ...) are counted too."""
    counts, seen, todo = collections.Counter(), set(), [jaxpr]
    while todo:
        current = todo.pop()
        if id(current) in seen:
            continue
        seen.add(id(current))
        for eqn in current.eqns:
            counts[_origin(eqn, by)] += 1
            todo.extend(_sub_jaxprs(eqn))
    return counts


def chunk_jaxpr(args):
    trainer = program_trainer(args)
    state = jax.eval_shape(trainer._init, jax.random.PRNGKey(0))
    return jax.make_jaxpr(trainer.run_chunk)(state).jaxpr


def markdown(counts: collections.Counter, args) -> str:
    total = sum(counts.values())
    lines = [f"# Chunk program equations by source ({args.method}, {args.num_envs} envs, "
             f"{args.resolution}x{args.resolution}, GRU {args.gru_size}, by {args.by})", "",
             f"{total:,} equations in all.", "", "| source | equations | share |", "|---|---:|---:|"]
    for name, n in counts.most_common(args.top):
        lines.append(f"| `{name}` | {n:,} | {n / total:.1%} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    p = errors.ArgumentParser(description=__doc__.splitlines()[0])
    add_program_args(p)
    p.add_argument("--by", choices=("file", "function"), default="file")
    p.add_argument("--top", type=flags.positive_int, default=30)
    p.add_argument("--out", type=Path, default=None, help="also write this markdown file")
    args = p.parse_args(argv)
    text = markdown(count_sources(chunk_jaxpr(args), args.by), args)
    print(text)
    if args.out is not None:
        write_text_atomic(args.out, text)


if __name__ == "__main__":
    sys.exit(errors.run(main))
