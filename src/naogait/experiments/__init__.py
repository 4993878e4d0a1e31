"""The thesis' chapter 6 experiments as seeded, parallel scenarios with a written report.

What a trial is and where it runs:

- :mod:`~naogait.experiments.spec`: the controller configurations, :class:`TrialSpec` and
  :class:`TrialRecord`.
- :mod:`~naogait.experiments.rig` and :mod:`~naogait.experiments.trials`: the simulation and
  engine of one trial, and the trial kinds (walk, tilt, push, ball) that run them.
- :mod:`~naogait.experiments.executors` and :mod:`~naogait.experiments.campaign`: local
  processes or a Dask cluster, and campaigns of many trials and parallel bisections.
- :mod:`~naogait.experiments.metrics`: the metrics, pure functions on numpy arrays.

What the sections are and what they report:

- :mod:`~naogait.experiments.plan`: grids, seeds and durations (full and quick).
- :mod:`~naogait.experiments.claims`: the thesis' claims the report checks, as one table.
- :mod:`~naogait.experiments.section`: the skeleton every section is declared with.
- The sections, numbered as in the thesis: :mod:`~naogait.experiments.gait` (6.2),
  :mod:`~naogait.experiments.tilt` (6.3.1), :mod:`~naogait.experiments.push` (6.3.2.1),
  :mod:`~naogait.experiments.ball` (6.3.2.2, 6.3.3) and :mod:`~naogait.experiments.beyond`
  (the push-recovery map and the fastest speeds), registered in
  :mod:`~naogait.experiments.scenarios`.
- :mod:`~naogait.experiments.results`, :mod:`~naogait.experiments.report` and
  :mod:`~naogait.experiments.figures`: comparisons with the thesis whose verdicts are
  computed from the numbers, and ``report.md``, ``metrics.json``, figures and videos.
- :mod:`~naogait.experiments.common`: number formats and record helpers of the sections.

``naogait reproduce`` runs them all.
"""
