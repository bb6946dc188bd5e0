"""Run directories: their layout, creating, resuming and batching runs, training them, and
reading back, exporting and evaluating their policies.

Modules, lowest first: ``layout`` (names, config.json, checkpoints, metrics logs),
``export`` (the compact policy format), ``policies`` (policies read back from run dirs and
exports, what ``gesjax.evaluate`` loads), ``prepare`` (new, resumed and batched runs),
``training`` (a batch of runs trained with ``gesjax.ppo.fit``, as ``gesjax.train`` does),
``tables`` (a run's evaluation written out, as ``gesjax.evaluate`` does). The package
imports only ``layout`` (and the file helpers of ``gesjax.files``), so that importing it stays
cheap.
"""

# Modules below this package (staging, gestures, sim, scenes) write their files with these
# helpers through this package's name; they live in gesjax.files, under every stage.
from gesjax.files import (check_writable, make_output_dir, write_json_atomic,  # noqa: F401
                          write_npz_atomic, write_text_atomic)
from gesjax.runs.layout import MetricsLog, format_duration, method_slug, read_config, run_name  # noqa: F401
