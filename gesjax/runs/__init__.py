"""Run directories: their layout, creating, resuming and batching runs, training them, and
reading back, exporting and evaluating their policies.

Modules, lowest first: ``layout`` (names, config.json, checkpoints, metrics logs),
``export`` (the compact policy format), ``policies`` (policies read back from run dirs and
exports, what ``gesjax.evaluate`` loads), ``prepare`` (new, resumed and batched runs),
``training`` (a batch of runs trained with ``gesjax.ppo.fit``, as ``gesjax.train`` does),
``tables`` (a run's evaluation written out, as ``gesjax.evaluate`` does). The package
imports only ``layout``, so that importing it stays cheap.
"""

from gesjax.runs.layout import MetricsLog, format_duration, method_slug, read_config, run_name  # noqa: F401
