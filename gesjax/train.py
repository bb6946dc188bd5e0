"""``python -m gesjax.train``: train a gesture-guided navigation agent with recurrent PPO.

Prints the config and the compile time, then one progress line per chunk of PPO updates;
writes a run directory (``gesjax.runs.layout``) with ``config.json``, ``metrics.jsonl``,
``metrics.csv``, atomic checkpoints and a final evaluation on the validation episodes.

Defaults depend on the machine: on a CPU a small run that finishes in minutes; on a GPU
the paper's 10M-step budget at 64×64. ``--resume RUN_DIR`` continues a run exactly where its
last checkpoint stopped (parameters, Adam state, RNG, env states and step). ``--seeds 1,2,3``
and ``--methods baseline,referencing`` train several runs in one jit (one compile), each into
its own ordinary run dir. The work is ``gesjax.runs.training.train_runs``'s.
"""

from __future__ import annotations

import sys

from gesjax import errors
from gesjax.experiment import enable_compilation_cache, given_train_flags, parse_train_args
from gesjax.runs.training import train_runs


def main(argv=None) -> int:
    cfg = parse_train_args(argv)
    given = given_train_flags(argv)
    enable_compilation_cache()
    return train_runs(cfg, given)


if __name__ == "__main__":
    sys.exit(errors.run(main))
