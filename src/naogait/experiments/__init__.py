"""The thesis' chapter 6 experiments as seeded, parallel scenarios with a written report.

- :mod:`naogait.experiments.metrics`: the metrics, pure functions on numpy arrays.
- :mod:`naogait.experiments.campaign`: trial specifications and a runner on local processes
  or a Dask cluster.
- :mod:`naogait.experiments.scenarios`: the experiments (6.2, 6.3.1, 6.3.2.1, 6.3.2.2, 6.3.3,
  the push-recovery map and the speed limits), per controller configuration.
- :mod:`naogait.experiments.report`: ``report.md``, figures, ``metrics.json`` and videos.

``naogait reproduce`` runs them all.
"""
