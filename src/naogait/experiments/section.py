"""The skeleton every experiment section is declared with.

A section declares its grid of cells (a controller configuration times the values of its
parameters, see :class:`Grid`) and its seeds, the parameters of one trial, how it reduces a
cell and how it turns the reductions into tables, metrics, figures and the simulation's side
of its claims (an :class:`Analysis`). The skeleton does the rest, the same for every section:
it makes the trial specs (and marks the filmed one), groups the records by cell, counts the
trials and errors, judges the section's claims of :data:`~naogait.experiments.claims.CLAIMS`
(:func:`~naogait.experiments.results.judge_section`), collects the video and its film strip,
sums the CPU time and returns the :class:`~naogait.experiments.results.SectionResult`.

- :class:`TrialSection`: a fixed set of trials, every cell run with every seed (thesis
  6.2 to 6.3.3).
- :class:`SearchSection`: one bisection per cell for the largest survived value of a
  disturbance, each level run with its seeds until its outcome is decided (the push-recovery
  map, the fastest speeds).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from naogait.errors import InvalidInput
from naogait.experiments.campaign import BisectionOutcome, BisectionProblem
from naogait.experiments.common import account_trials, collect_videos
from naogait.experiments.plan import Plan
from naogait.experiments.results import Measured, SectionResult, Table, judge_section
from naogait.experiments.spec import CONTROLLER_NAMES, ParamValue, TrialRecord, TrialSpec

__all__ = ["CONTROLLER", "Analysis", "Axis", "Cell", "Cells", "Grid", "SearchSection",
           "Section", "TrialSection", "Video", "configuration_table"]  # fmt: skip

#: Name of the axis of controller configurations (the trials' ``controller``).
CONTROLLER = "controller"

#: One value per axis of a grid, in the axes' order.
Cell = tuple[Any, ...]
#: The records of a section by cell, every cell of the grid present, in grid order.
Cells = dict[Cell, list[TrialRecord]]


@dataclass(frozen=True)
class Axis:
    """One dimension of a section's grid.

    Attributes:
        name: :data:`CONTROLLER` (the trials' controller configurations) or the name of a
            parameter (``"step"``, ``"impulse"``).
        values: The values, in report order.
    """

    name: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Grid:
    """The cells of a section (every combination of the axes' values) and its seeds.

    Attributes:
        axes: The axes, the slowest-varying first; exactly one is :data:`CONTROLLER`.
        seeds: Seeds run in every cell (or at every level of a search, until the level
            is decided).
    """

    axes: tuple[Axis, ...]
    seeds: tuple[int, ...]

    def __post_init__(self) -> None:
        names = [a.name for a in self.axes]
        if names.count(CONTROLLER) != 1 or len(set(names)) != len(names):
            raise InvalidInput(f"grid axes must have unique names, one of them "
                               f"{CONTROLLER!r}, got {names}")  # fmt: skip
        if not self.seeds:
            raise InvalidInput("grid seeds must not be empty")

    @property
    def cells(self) -> list[Cell]:
        """Every cell, the first axis varying slowest."""
        return list(itertools.product(*(a.values for a in self.axes)))

    def controller(self, cell: Cell) -> str:
        """The controller configuration of a cell."""
        return cell[[a.name for a in self.axes].index(CONTROLLER)]


@dataclass(frozen=True)
class Video:
    """The trial a section films: the first seed of one cell.

    Attributes:
        cell: The filmed cell.
        file: File name of the MP4 in the report's ``videos/``.
        filmstrip: Figure key of a film strip drawn from the video, or None.
        event: Time of the event the film strip starts at [s].
    """

    cell: Cell
    file: str
    filmstrip: str | None = None
    event: float = 0.0


@dataclass(frozen=True)
class Analysis:
    """What a section makes of its reduced cells.

    Attributes:
        summary: What was run, in one paragraph.
        configuration: Parameters of the runs (report and ``metrics.json``), in order.
        tables: The section's tables.
        measured: The simulation's side of each of the section's claims, by claim id.
        metrics: Plain numbers for ``metrics.json``.
        figures: Figure data by figure key.
    """

    summary: str
    configuration: dict[str, Any]
    tables: list[Table]
    measured: dict[str, Measured]
    metrics: dict[str, Any]
    figures: dict[str, Any] = field(default_factory=dict)


def _no_video(plan: Plan) -> Video | None:
    return None


def _cpu_time(records: Sequence[TrialRecord]) -> float:
    return float(sum(r.result.get("cpu_time", 0.0) for r in records if r.ok))


def _result(key: str, title: str, seeds: tuple[int, ...], records: Sequence[TrialRecord],
            analysis: Analysis, videos: dict[str, bytes], video: Video | None,
            ) -> SectionResult:  # fmt: skip
    res = SectionResult(key, title, summary=analysis.summary,
                        configuration=analysis.configuration, seeds=seeds,
                        tables=analysis.tables,
                        comparisons=judge_section(key, analysis.measured),
                        metrics=analysis.metrics, figures=dict(analysis.figures),
                        videos=videos)  # fmt: skip
    account_trials(res, records)
    if video is not None and video.filmstrip is not None and videos:
        res.figures[video.filmstrip] = {"video": next(iter(videos)), "event": video.event}
    res.cpu_time = _cpu_time(records)
    return res


@dataclass(frozen=True)
class TrialSection:
    """A section of fixed trials: every cell of its grid with every seed.

    Attributes:
        key: Section number (``"6.2"``).
        title: Title in the report.
        kind: Trial kind (a key of :data:`naogait.experiments.trials.TRIALS`).
        grid: ``plan -> Grid``.
        params: ``(plan, cell, seed) -> parameters`` of one trial (SI units); the skeleton
            adds ``video=True`` to the filmed trial.
        reduce: ``(plan, cell, records) -> statistics`` of one cell (its records in seed
            order, failed trials included).
        analyse: ``(plan, cells, statistics by cell) -> Analysis``.
        video: ``plan -> Video`` filmed when the plan names the section in ``videos``.
    """

    key: str
    title: str
    kind: str
    grid: Callable[[Plan], Grid]
    params: Callable[[Plan, Cell, int], dict[str, ParamValue]]
    reduce: Callable[[Plan, Cell, list[TrialRecord]], Any]
    analyse: Callable[[Plan, Cells, dict[Cell, Any]], Analysis]
    video: Callable[[Plan], Video | None] = _no_video

    def _filmed(self, plan: Plan) -> Video | None:
        return self.video(plan) if self.key in plan.videos else None

    def _trials(self, plan: Plan) -> list[tuple[Cell, TrialSpec]]:
        grid, video = self.grid(plan), self._filmed(plan)
        out = []
        for cell in grid.cells:
            for seed in grid.seeds:
                params = self.params(plan, cell, seed)
                if video is not None and cell == video.cell and seed == grid.seeds[0]:
                    params = {**params, "video": True}
                out.append((cell, TrialSpec.make(self.key, self.kind, seed,
                                                 grid.controller(cell), **params)))
        return out

    def specs(self, plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
        """The section's trials in grid order, and the video file of the filmed one."""
        specs = [spec for _, spec in self._trials(plan)]
        video = self._filmed(plan)
        names = {s: video.file for s in specs if video is not None and s.param("video", False)}
        return specs, names

    def result(self, plan: Plan, records: Sequence[TrialRecord],
               videos: Mapping[TrialSpec, str]) -> SectionResult:  # fmt: skip
        """The section's result from the records of :meth:`specs`, in the same order.

        Raises:
            InvalidInput: The records are not those of the section's trials.
        """
        trials = self._trials(plan)
        if [spec for _, spec in trials] != [r.spec for r in records]:
            raise InvalidInput(f"section {self.key}: records must be those of its trials, "
                               f"in their order")  # fmt: skip
        grid = self.grid(plan)
        cells: Cells = {cell: [] for cell in grid.cells}
        for (cell, _), record in zip(trials, records, strict=True):
            cells[cell].append(record)
        stats = {cell: self.reduce(plan, cell, rs) for cell, rs in cells.items()}
        return _result(self.key, self.title, grid.seeds, records,
                       self.analyse(plan, cells, stats), collect_videos(records, videos),
                       self._filmed(plan))  # fmt: skip


@dataclass(frozen=True)
class SearchSection:
    """A section of searches: per cell, a bisection for the largest survived value.

    Attributes:
        key: Section name (``"map"``).
        title: Title in the report.
        kind: Trial kind of every level.
        grid: ``plan -> Grid`` (the seeds of every level).
        bracket: ``(plan, cell) -> (lo, hi, tol)`` of the cell's search.
        params: ``(plan, cell, value, seed) -> parameters`` of one trial at a level.
        name: ``cell -> key`` of the cell's search (metrics and tables).
        analyse: ``(plan, outcome by cell) -> Analysis``.
        survived: ``(plan, record) -> bool``, whether a trial counts as survived; None: it
            ran and did not fall.
    """

    key: str
    title: str
    kind: str
    grid: Callable[[Plan], Grid]
    bracket: Callable[[Plan, Cell], tuple[float, float, float]]
    params: Callable[[Plan, Cell, float, int], dict[str, ParamValue]]
    name: Callable[[Cell], str]
    analyse: Callable[[Plan, dict[Cell, BisectionOutcome]], Analysis]
    survived: Callable[[Plan, TrialRecord], bool] | None = None

    def _level(self, plan: Plan, grid: Grid, cell: Cell, value: float) -> list[TrialSpec]:
        return [TrialSpec.make(self.key, self.kind, seed, grid.controller(cell),
                               **self.params(plan, cell, value, seed))
                for seed in grid.seeds]  # fmt: skip

    def problems(self, plan: Plan) -> list[BisectionProblem]:
        """One bisection per cell, in grid order."""
        grid = self.grid(plan)
        extra = {} if self.survived is None else {
            "survived": functools.partial(self.survived, plan)}
        return [BisectionProblem(self.name(cell), *self.bracket(plan, cell),
                                 functools.partial(self._level, plan, grid, cell), **extra)
                for cell in grid.cells]  # fmt: skip

    def result(self, plan: Plan, outcomes: Sequence[BisectionOutcome]) -> SectionResult:
        """The section's result from the outcomes of :meth:`problems`, in the same order.

        Raises:
            InvalidInput: The outcomes are not those of the section's searches.
        """
        grid = self.grid(plan)
        if [o.problem.key for o in outcomes] != [self.name(c) for c in grid.cells]:
            raise InvalidInput(f"section {self.key}: outcomes must be those of its "
                               f"searches, in their order")  # fmt: skip
        # the trials the levels were decided with; a shared trial counts once
        records = list({r.spec: r for o in outcomes for r in o.records}.values())
        analysis = self.analyse(plan, dict(zip(grid.cells, outcomes, strict=True)))
        return _result(self.key, self.title, grid.seeds, records, analysis, {}, None)


#: A section of either kind.
Section = TrialSection | SearchSection


def configuration_table(title: str, lead: Sequence[str], values: Sequence[Any],
                        controllers: Sequence[str], row: Callable[[Any], Sequence[str]],
                        cell: Callable[[str, Any], str]) -> Table:  # fmt: skip
    """A table with one row per value and one column per controller configuration.

    Args:
        title: Caption.
        lead: Headers of the columns that describe the value.
        values: One per row (step sizes, impulses, directions).
        controllers: One column each, headed by its readable name.
        row: ``value -> cells`` of the lead columns.
        cell: ``(controller, value) -> text`` of a configuration's cell.
    """
    return Table(title, (*lead, *(CONTROLLER_NAMES[c] for c in controllers)),
                 tuple((*row(v), *(cell(c, v) for c in controllers)) for v in values))
