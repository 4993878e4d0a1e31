"""Plant identification: the simulated NAO measured the way the thesis measured its robot.

The ``thesis`` reality-gap preset stands for the robot of the thesis. Where the thesis
measured that robot's hardware (chapter 3) or its open-loop behaviour (chapter 6), the same
measurement runs on the simulated robot and is set beside the thesis' number:

- :mod:`~naogait.experiments.identification.targets`: the targets and how they are measured;
- :mod:`~naogait.experiments.identification.measure`: one measurement on one robot;
- :mod:`~naogait.experiments.identification.run`: all of them over seeds, reduced to the
  targets, the ablation and the numerics check.

``naogait identify`` runs it; ``docs/plant-identification.md`` holds the results.
"""

from naogait.experiments.identification.run import (
    TargetResult,
    ablation_gaps,
    format_table,
    identify,
    measure_all,
    numerics_configs,
    summarise,
)
from naogait.experiments.identification.targets import (
    DEFAULT_IDENTIFICATION,
    TARGETS,
    IdentificationConfig,
    Target,
)

__all__ = ["DEFAULT_IDENTIFICATION", "TARGETS", "IdentificationConfig", "Target",
           "TargetResult", "ablation_gaps", "format_table", "identify", "measure_all",
           "numerics_configs", "summarise"]
