"""What may import what inside ``naogait.experiments`` (docs/architecture-experiments.md).

The modules form layers: a module imports from its own layer or the layers below, never
from above. Only the trial rig, the trial kinds and the plant identification (which measures
the simulated robot itself, the way the thesis measured its robot) reach into the engine and
the simulator.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

PREFIX = "naogait.experiments."

#: Lowest first: data and pure functions, comparisons and execution, trials, the campaign,
#: the skeleton, the sections, and what runs and reports them.
LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"spec", "metrics", "claims", "plan"}),
    frozenset({"results", "executors", "common", "figures"}),
    frozenset({"rig", "trials", "identification"}),
    frozenset({"campaign"}),
    frozenset({"section"}),
    frozenset({"gait", "tilt", "push", "ball", "beyond"}),
    frozenset({"scenarios", "report"}),
)
#: Modules that may import the rest of naogait's robot (engine, walk, balance, model, sim).
ROBOT_IMPORTS = {"rig": {"engine", "model", "sim", "walk"}, "trials": {"sim"}, "beyond": {"walk"},
                 "identification": {"engine", "model", "sim"}}
ROBOT = ("engine", "walk", "balance", "model", "sim", "backends")


def _import_graph():
    path = Path(__file__).resolve().parents[1] / "test_architecture.py"
    spec = importlib.util.spec_from_file_location("_architecture", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.import_graph()


GRAPH = {name: deps for name, deps in _import_graph().items() if name.startswith(PREFIX)}


def short(name: str) -> str:
    """``naogait.experiments.metrics.phase`` -> ``metrics``."""
    return name[len(PREFIX):].split(".")[0]


def layer(name: str) -> int:
    return next(i for i, members in enumerate(LAYERS) if short(name) in members)


def test_every_module_has_a_layer():
    assert {short(n) for n in GRAPH} == set().union(*LAYERS)


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_imports_go_down_the_layers(name):
    upward = sorted(d for d in GRAPH[name] if d.startswith(PREFIX) and layer(d) > layer(name))
    assert not upward, f"{name} imports from a layer above: {upward}"


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_only_the_rig_reaches_into_the_robot(name):
    parts = (d.split(".") for d in GRAPH[name])
    robot = {p[1] for p in parts if len(p) > 1 and p[1] in ROBOT}
    assert robot <= ROBOT_IMPORTS.get(short(name), set()), (name, robot)
