"""A run's evaluation written out, as ``gesjax.evaluate`` writes it: ``table1.{md,csv}``,
``table2.{md,csv}``, ``results.json`` and ``episodes.npz`` (``gesjax.episode_records``), all
of them or none."""

from __future__ import annotations

from pathlib import Path

from gesjax import episode_records
from gesjax.evaluation import SplitsEvaluator
from gesjax.experiment import LEGACY_LEARNER, TrainConfig
from gesjax.files import write_json_atomic
from gesjax.report import STOP_LIMITS, table1, table2, to_csv, to_markdown
from gesjax.runs.policies import load_runs
from gesjax.staging import staged


def evaluate_runs(sources: list[tuple[Path, Path]], outs: list[tuple[Path, str]], splits, episodes_per_scene: int,
                  seed: int = 0, batch_size: int = 256, limits=STOP_LIMITS, loaded=None) -> None:
    """Evaluate runs of one config (``sources``: (run dir, checkpoint)) with one compiled
    evaluator on ``splits`` and write each run's tables to its ``outs`` entry (a directory
    checked for writing, and the flag that names it); ``limits``: the stop limits printed;
    ``loaded``: the runs' ``load_runs(sources)`` where read already."""
    configs, policy, all_params = loaded or load_runs(sources)
    evaluate = SplitsEvaluator(configs[0], policy, splits, episodes_per_scene, seed=seed,
                               batch_size=batch_size, methods=[c.method for c in configs])
    for (_, ckpt), cfg, params, out in zip(sources, configs, all_params, outs):
        metrics = evaluate.episode_metrics(params, cfg.method)
        records = episode_records.from_metrics(metrics, evaluate.env.scenes.names)
        write_tables(out, evaluate.summaries(metrics), records, splits, limits, cfg, ckpt, seed, episodes_per_scene)


def write_tables(out: tuple[Path, str], summaries: dict, records: dict, splits, limits, cfg: TrainConfig, ckpt: Path,
                 seed: int, episodes_per_scene: int) -> None:
    """table1/table2 (md, csv), results.json and episodes.npz of one run's per-split
    summaries and per-episode records, into ``out`` (a directory and the flag naming it),
    all of them or none (``staged``)."""
    target, flag = out
    results = {split: {"summary": summaries[split], "episodes": summaries[split]["average"]["1"]["episodes"],
                       "per_scene": episode_records.per_scene(records, split)}
               for split in splits}
    for split in splits:
        print(f"{ckpt} {split} ({results[split]['episodes']:,d} episodes): "
              + "  ".join(f"SR@{lim} {summaries[split]['average'][lim]['SR']:.1f}%" for lim in limits), flush=True)
    t1, t2 = table1(summaries), table2(summaries[splits[-1]])
    title = f"{cfg.method} on {cfg.room_type} ({ckpt})"
    with staged(target, flag) as out:
        (out / "table1.md").write_text(f"# Table 1 layout: {title}\n\n" + to_markdown(t1))
        (out / "table2.md").write_text(f"# Table 2 layout ({splits[-1]}): {title}\n\n" + to_markdown(t2))
        (out / "table1.csv").write_text(to_csv(t1))
        (out / "table2.csv").write_text(to_csv(t2))
        write_json_atomic(out / "results.json", {"checkpoint": str(ckpt), "method": cfg.method,
                                                 "room_type": cfg.room_type, "physics": cfg.physics,
                                                 "gesture_encoder": cfg.gesture_encoder,
                                                 "image_encoder": cfg.image_encoder,
                                                 "centre_gestures": cfg.centre_gestures,
                                                 "flip": cfg.flip,
                                                 "human": cfg.human,
                                                 "scene_version": cfg.scene_version,
                                                 **{k: getattr(cfg, k) for k in LEGACY_LEARNER},
                                                 "seed": seed,
                                                 "train_seed": cfg.seed,
                                                 "episodes_per_scene": episodes_per_scene,
                                                 "splits": results})
        episode_records.write(out / episode_records.FILE_NAME, records)
    print(to_markdown(t2), end="")
    print(f"tables written to {target}")
