"""The thesis' chapter 6 experiments as seeded, parallel scenarios with a written report.

- :mod:`~naogait.experiments.metrics`: the metrics, pure functions on numpy arrays.
- :mod:`~naogait.experiments.campaign`: trial specifications and a runner on local processes
  or a Dask cluster, with parallel bisections.
- :mod:`~naogait.experiments.trials`: one seeded simulation per trial specification.
- :mod:`~naogait.experiments.plan`: grids, seeds and durations (full and quick).
- The sections, numbered as in the thesis: :mod:`~naogait.experiments.gait` (6.2),
  :mod:`~naogait.experiments.tilt` (6.3.1), :mod:`~naogait.experiments.push` (6.3.2.1),
  :mod:`~naogait.experiments.ball` (6.3.2.2, 6.3.3) and :mod:`~naogait.experiments.beyond`
  (the push-recovery map and the fastest speeds), registered in
  :mod:`~naogait.experiments.scenarios`.
- :mod:`~naogait.experiments.results` and :mod:`~naogait.experiments.report`: comparisons with
  the thesis whose verdicts are computed from the numbers, and ``report.md``, figures,
  ``metrics.json`` and videos.

``naogait reproduce`` runs them all.
"""
