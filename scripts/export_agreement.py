"""How closely a compact export acts like another of the same policy (e.g. int8 against float16):
both evaluated on the same fixed episodes with the same action-sampling keys, their per-episode
success and SPL compared, and the share of episodes whose outcome (success within 1 and within
unlimited stops) is the same.

    python scripts/export_agreement.py --run-dir A --other-run-dir B --split test --episodes-per-scene 50
"""

from __future__ import annotations

import json
import sys

import numpy as np

from gesjax.runs.policies import load_policy
from gesjax import errors
from gesjax.errors import UserError
from gesjax.evaluation import SplitsEvaluator, stop_limit_arrays


def main(argv=None) -> int:
    p = errors.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run-dir", required=True)
    p.add_argument("--other-run-dir", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--episodes-per-scene", type=int, default=50)
    p.add_argument("--batch-size", type=int, default=256)
    args = p.parse_args(argv)
    cfg, policy, params, _ = load_policy(args.run_dir)
    other_cfg, _, other, _ = load_policy(args.other_run_dir)
    if other_cfg != cfg:
        raise UserError(f"{args.other_run_dir}: its config differs from {args.run_dir}'s")
    evaluate = SplitsEvaluator(cfg, policy, (args.split,), args.episodes_per_scene,
                               batch_size=args.batch_size)
    per = [stop_limit_arrays(evaluate.episode_metrics(p)[args.split]) for p in (params, other)]
    report = {"split": args.split, "episodes": int(per[0][0].shape[0])}
    for name, (success, spl) in zip(("run", "other"), per):
        report[name] = {"SR@1": 100 * float(success[:, 0].mean()), "SR@inf": 100 * float(success[:, -1].mean()),
                        "SPL@1": 100 * float(spl[:, 0].mean())}
    same = per[0][0] == per[1][0]
    report["same_outcome_@1_%"] = 100 * float(same[:, 0].mean())
    report["same_outcome_@inf_%"] = 100 * float(same[:, -1].mean())
    report["max_spl_difference_@1"] = float(np.abs(per[0][1][:, 0] - per[1][1][:, 0]).max())
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(errors.run(main))
