"""Analysis of trained policies: is the gesture's meaning learned?

Modules, one job each:

- ``trajectories``: a policy on fixed episodes with every step recorded, first-person frames;
- ``conditions``: SR/SPL under shuffled gestures or other personas, paired differences
  (``gesjax.statistics``);
- ``intervention``: the agent's turning with and without the rejective gesture;
- ``probe``: linear probes of the GRU state for the target's bearing (numpy);
- ``embedding``: PCA of the gesture encoder's output over pointed bearings (numpy SVD);
- ``evidence``: the pieces above as JSON-able results and markdown;
- ``episode_factors``: SR@1 gains over the baseline split by facts of the saved episodes (a
  same-category distractor in the scene; starting turned away from the target), from the runs'
  episode records (``results/factors.md``);
- ``plots``: matplotlib figures (trajectories over the map, gesture response, frames,
  SR/SPL against stops, embedding, probe).

Runs and exports are read back by ``gesjax.runs.policies`` (``load_run``, ``eval_episodes``)
and exported by ``gesjax.runs.policies.export_run`` (``python -m gesjax.analysis export``).
``python -m gesjax.analysis --help`` lists the command-line tools; ``notebooks/analysis.ipynb``
shows the figures for one run per method.
"""
