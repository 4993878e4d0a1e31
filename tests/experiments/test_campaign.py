"""Campaign runner: local processes and a Dask LocalCluster through the same code path."""

from __future__ import annotations

import concurrent.futures as cf
import math
import pickle
import random
from collections import Counter

import pytest

from naogait.errors import InvalidInput
from naogait.experiments.campaign import BisectionProblem, Campaign, probe_trial, run_trial
from naogait.experiments.executors import DaskExecutor, LocalExecutor, make_executor
from naogait.experiments.metrics import bisect_threshold, survives_over_seeds
from naogait.experiments.spec import TrialSpec

# Two LocalClusters in parallel test workers (pytest -n 2) both try the default HTTP port
# of a Dask node; the second moves elsewhere and says so. Nothing is wrong.
pytestmark = pytest.mark.filterwarnings("ignore:Port 8787 is already in use")


def probe_specs(values, threshold=1.7, seeds=(0, 1, 2)):
    return [TrialSpec.make("probe", "probe", s, "am", value=float(v), threshold=threshold)
            for v in values for s in seeds]  # fmt: skip


def crashing_trial(spec):
    if spec.seed == 1:
        import os

        os._exit(3)  # a worker dying in native code
    return probe_trial(spec)


def broken_trial(spec):
    if spec.seed == 1:
        raise RuntimeError("boom")
    return probe_trial(spec)


def seeded_trial(spec):
    """Seed k of a synthetic robot falls at ``value >= thresholds[k]``.

    A seed listed in ``broken`` raises instead of falling (a broken trial counts as a fall).
    """
    value = float(spec.param("value"))
    falls = value >= spec.param("thresholds")[spec.seed]
    if falls and spec.seed in spec.param("broken"):
        raise RuntimeError(f"seed {spec.seed} broke at {value}")
    return {"fell": falls, "value": value, "seed": spec.seed}


def seeded_problem(key, thresholds, lo=0.0, hi=4.0, tol=0.05, quorum=1.0, tag=None,
                   broken=()):  # fmt: skip
    """A search over :func:`seeded_trial`; problems with the same ``tag`` share trials."""

    def specs(value):
        return [TrialSpec.make("bisect", "probe", k, "am", value=value, thresholds=thresholds,
                               broken=broken, tag=key if tag is None else tag)
                for k in range(len(thresholds))]  # fmt: skip

    return BisectionProblem(key, lo, hi, tol, specs, quorum)


def sequential_threshold(problem):
    """The threshold of a problem by the sequential search, every seed run at every level."""
    thresholds = problem.specs(problem.lo)[0].param("thresholds")
    return bisect_threshold(
        lambda v: survives_over_seeds([v < t for t in thresholds], problem.quorum),
        problem.lo, problem.hi, problem.tol)  # fmt: skip


def fewest_trials(problem):
    """The trials a search needs, found by running its levels one seed at a time.

    Each level runs its seeds in the order the campaign documents (by the lowest value they
    fell at earlier in the search, then by the highest value they survived, then in seed
    order) and stops at the first trial that decides it.
    """
    thresholds = problem.specs(problem.lo)[0].param("thresholds")
    size = len(thresholds)
    needed = math.ceil(problem.quorum * size - 1e-12)
    fell_at, survived_at, total = {}, {}, 0
    for value, _ in sequential_threshold(problem).evaluations:
        order = sorted(range(size), key=lambda k: (fell_at.get(k, math.inf),
                                                   survived_at.get(k, -math.inf), k))  # fmt: skip
        ok = fell = 0
        for k in order:
            total += 1
            if value < thresholds[k]:
                ok += 1
                survived_at[k] = max(survived_at.get(k, -math.inf), value)
            else:
                fell += 1
                fell_at[k] = min(fell_at.get(k, math.inf), value)
            if ok >= needed or fell > size - needed:
                break
    return total


class ScriptedExecutor:
    """An in-process executor with ``workers`` workers whose trials end in a chosen order.

    A submitted trial starts at once if a worker is free, else it queues (and can be cancelled
    until it starts). Each ``wait_first`` ends one started trial, the one ``pick`` chooses
    from the started trials in start order (the oldest by default), and only then calls the
    trial function. A started trial runs to its end, as on a pool, unless ``stoppable``: then
    cancelling drops it too (as a Dask cluster forgets a cancelled future).
    """

    def __init__(self, workers, pick=None, stoppable=False):
        self.workers = workers
        self.pick = pick or (lambda started: started[0])
        self.stoppable = stoppable
        self.started, self.queued, self.calls = [], [], {}
        self.submitted, self.runs, self.in_flight, self.peak = [], [], [], 0

    def submit(self, fn, spec):
        future = cf.Future()
        self.calls[future] = (fn, spec)
        self.submitted.append(spec)
        self.queued.append(future)
        self._start()
        return future

    def _start(self):
        while self.queued and len(self.started) < self.workers:
            self.started.append(self.queued.pop(0))
        self.peak = max(self.peak, len(self.started))

    def wait_first(self, futures):
        asked = set(futures)
        candidates = [f for f in self.started if f in asked]
        assert candidates, "waiting for trials that never start"
        self.in_flight.append([self.calls[f][1] for f in self.started])
        future = self.pick(candidates)
        self.started.remove(future)
        fn, spec = self.calls.pop(future)
        self.runs.append(spec)
        try:
            future.set_result(fn(spec))
        except Exception as exc:
            future.set_exception(exc)
        self._start()
        return {future}

    def cancel(self, future):
        if future in self.queued:
            self.queued.remove(future)
        elif self.stoppable and future in self.started:
            self.started.remove(future)
            self._start()
        else:
            return False
        del self.calls[future]
        return future.cancel()

    def close(self):
        pass


def mixed_problems():
    """Searches with per-seed thresholds: quorums, shared trials, censoring, broken trials."""
    return [
        seeded_problem("all", (3.1, 1.3, 2.2)),
        seeded_problem("majority", (3.1, 1.3, 2.2), quorum=0.5),
        seeded_problem("two of three", (0.7, 2.9, 1.9), quorum=2 / 3),
        seeded_problem("same trials", (3.1, 1.3, 2.2), tag="all"),
        seeded_problem("shifted", (3.1, 1.3, 2.2), lo=1.0, tag="all"),
        seeded_problem("broken", (2.5, 0.9, 3.6), broken=(1,)),
        seeded_problem("falls at lo", (2.0, 0.3, 2.0), lo=0.5),
        seeded_problem("survives hi", (4.5, 5.0, 6.0)),
        seeded_problem("one seed", (1.75,), tol=0.01),
        seeded_problem("five seeds", (2.4, 3.3, 1.1, 3.9, 1.6), tol=0.02),
    ]


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)  # fmt: skip
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def process_pool():
    ex = LocalExecutor(2)
    yield ex
    ex.close()


@pytest.fixture(params=["serial", "processes", "dask"])
def executor(request):
    if request.param == "serial":
        return LocalExecutor(1)
    if request.param == "processes":
        return request.getfixturevalue("process_pool")
    return DaskExecutor(request.getfixturevalue("dask_client"))


def test_map_returns_records_in_spec_order(executor):
    specs = probe_specs([0.5, 2.0, 1.0, 3.0])
    records = Campaign(executor, probe_trial, progress=False).map(specs)
    assert [r.spec for r in records] == specs
    assert all(r.ok for r in records)
    assert [r.result["fell"] for r in records] == [s.param("value") >= 1.7 for s in specs]


def test_workers_are_separate_processes(executor):
    import os

    records = Campaign(executor, probe_trial, progress=False).map(probe_specs([0.1] * 4))
    pids = {r.result["pid"] for r in records}
    if isinstance(executor, LocalExecutor) and executor.workers == 1:
        assert pids == {os.getpid()}
    else:
        assert os.getpid() not in pids


def test_bisection_campaign_matches_the_sequential_bisection(executor):
    # A synthetic robot that survives values below 1.7 for seeds 0 and 1 but only below 1.3
    # for seed 2: with every seed required the threshold is 1.3, with a majority 1.7.
    def specs(value):
        return [TrialSpec.make("map", "probe", s, "am", value=value,
                               threshold=1.3 if s == 2 else 1.7) for s in (0, 1, 2)]  # fmt: skip

    problems = [BisectionProblem("all", 0.0, 4.0, 0.01, specs),
                BisectionProblem("majority", 0.0, 4.0, 0.01, specs, quorum=0.5)]  # fmt: skip
    outcomes = Campaign(executor, probe_trial, progress=False).bisect(problems)
    for outcome, truth in zip(outcomes, (1.3, 1.7), strict=True):
        th = outcome.threshold
        assert th.lower < truth <= th.upper and th.upper - th.lower <= 0.01
        reference = bisect_threshold(lambda v, t=truth: v < t, 0.0, 4.0, 0.01)
        assert [v for v, _ in th.evaluations] == [v for v, _ in reference.evaluations]
        assert all(r.ok for r in outcome.records)
        assert len(outcome.records) <= 3 * len(th.evaluations)


def test_bisection_censored_searches_stop_at_once(executor):
    problems = [
        BisectionProblem("always", 0.0, 1.0, 0.1, lambda v: probe_specs([v], 5.0)),
        BisectionProblem("never", 0.5, 1.0, 0.1, lambda v: probe_specs([v], 0.1)),
    ]
    up, down = Campaign(executor, probe_trial, progress=False).bisect(problems)
    assert up.threshold.censored == "above" and up.threshold.lower == 1.0
    assert down.threshold.censored == "below" and math.isnan(down.threshold.value)


def test_a_failing_trial_is_recorded_not_fatal(process_pool):
    records = Campaign(process_pool, broken_trial, progress=False).map(probe_specs([0.5]))
    assert [r.ok for r in records] == [True, False, True]
    assert records[1].error.startswith("RuntimeError: boom")
    # A failed trial counts as not survived in a bisection.
    problem = BisectionProblem("x", 0.0, 1.0, 0.1, lambda v: probe_specs([v]))
    assert not problem.survived(records[1])


def test_spec_is_picklable_hashable_and_validated():
    spec = TrialSpec.make("6.2", "walk", 3, "am_timing", step=0.02, direction="forward")
    assert pickle.loads(pickle.dumps(spec)) == spec
    assert hash(spec) == hash(TrialSpec.make("6.2", "walk", 3, "am_timing",
                                             direction="forward", step=0.02))  # fmt: skip
    assert spec.param("step") == 0.02 and spec.param("missing", None) is None
    assert "6.2/walk/am_timing/seed3" in spec.label
    assert spec.as_dict()["params"] == {"direction": "forward", "step": 0.02}
    assert pickle.loads(pickle.dumps(run_trial)) is run_trial
    with pytest.raises(InvalidInput, match="controller must be one of"):
        TrialSpec.make("6.2", "walk", 0, "closed_loop")
    with pytest.raises(InvalidInput, match="seed must be a non-negative int"):
        TrialSpec.make("6.2", "walk", -1, "am")
    with pytest.raises(InvalidInput, match="missing parameter 'step'"):
        TrialSpec.make("6.2", "walk", 0, "am").param("step")
    with pytest.raises(InvalidInput, match="unique names"):
        TrialSpec("6.2", "walk", 0, "am", (("a", 1), ("a", 2)))


def test_executor_bad_input():
    with pytest.raises(InvalidInput, match="jobs must be an int >= 1"):
        LocalExecutor(0)
    with pytest.raises(InvalidInput, match="cluster address must not be empty"):
        DaskExecutor("")
    assert isinstance(make_executor(jobs=1), LocalExecutor)


def test_bisections_share_equal_trials():
    # Two searches over the same trials (and one shifted) run each distinct spec once.
    calls = []

    def counting(spec):
        calls.append(spec)
        return probe_trial(spec)

    def specs(value):
        return probe_specs([value], threshold=1.7, seeds=(0, 1))

    problems = [BisectionProblem("a", 0.0, 4.0, 0.5, specs),
                BisectionProblem("b", 0.0, 4.0, 0.5, specs),
                BisectionProblem("c", 0.0, 2.0, 0.5, specs)]  # fmt: skip
    outcomes = Campaign(LocalExecutor(1), counting, progress=False).bisect(problems)
    assert len(calls) == len(set(calls))
    assert outcomes[0].threshold == outcomes[1].threshold
    for o in outcomes:
        assert o.threshold.lower < 1.7 <= o.threshold.upper
    # "a" and "c" both start at 0, so "c" reuses those trials: fewer calls than levels x seeds.
    levels = sum(len(o.threshold.evaluations) for o in outcomes)
    assert len(calls) < 2 * levels


def test_a_crashed_worker_is_recorded_and_the_pool_replaced():
    ex = LocalExecutor(2)
    try:
        campaign = Campaign(ex, crashing_trial, progress=False)
        records = campaign.map(probe_specs([0.5]))
        assert not records[1].ok and "BrokenProcessPool" in records[1].error
        again = Campaign(ex, probe_trial, progress=False).map(probe_specs([0.5, 3.0]))
        assert all(r.ok for r in again)
        assert [r.result["fell"] for r in again] == [False] * 3 + [True] * 3
    finally:
        ex.close()


def test_bisection_outcomes_equal_the_sequential_search(executor):
    problems = mixed_problems()
    outcomes = Campaign(executor, seeded_trial, progress=False).bisect(problems)
    for problem, outcome in zip(problems, outcomes, strict=True):
        assert outcome.problem is problem
        assert outcome.threshold == sequential_threshold(problem), problem.key
    broken = outcomes[5].records
    assert any(not r.ok and "RuntimeError: seed 1 broke" in r.error for r in broken)


@pytest.mark.parametrize("workers", [1, 2, 3, 8, 50])
@pytest.mark.parametrize("pick", ["oldest", "newest", "random"])
@pytest.mark.parametrize("stoppable", [False, True])
def test_bisection_outcomes_do_not_depend_on_workers_nor_completion_order(
        workers, pick, stoppable):  # fmt: skip
    ex = ScriptedExecutor(workers, {"oldest": lambda started: started[0],
                                    "newest": lambda started: started[-1],
                                    "random": random.Random(workers).choice}[pick],
                          stoppable)  # fmt: skip
    problems = mixed_problems()
    outcomes = Campaign(ex, seeded_trial, progress=False).bisect(problems)
    for problem, outcome in zip(problems, outcomes, strict=True):
        assert outcome.threshold == sequential_threshold(problem), problem.key
        # a level stops at the trial that decides it
        assert len(outcome.records) <= sum(len(problem.specs(v)) for v, _ in
                                           outcome.threshold.evaluations)  # fmt: skip
    assert ex.peak <= workers
    assert len(ex.runs) == len(set(ex.runs))  # equal trials run once, shared
    if not stoppable:  # else a trial cancelled for one level may be started again for another
        assert len(ex.submitted) == len(set(ex.submitted))
    assert not ex.started and not ex.queued


def test_a_level_runs_its_likeliest_falling_seed_first():
    # Seed 0 falls at 4 first; at 3 it survives and seed 1 falls: 12 trials instead of 15.
    calls = []

    def counting(spec):
        calls.append(spec)
        return seeded_trial(spec)

    problem = seeded_problem("p", (3.9, 2.6, 3.3), tol=0.5)
    (outcome,) = Campaign(LocalExecutor(1), counting, progress=False).bisect([problem])
    assert outcome.threshold == sequential_threshold(problem)
    assert [v for v, _ in outcome.threshold.evaluations] == [0.0, 4.0, 2.0, 3.0, 2.5]
    assert [(s.param("value"), s.seed) for s in calls] == [
        (0.0, 0), (0.0, 1), (0.0, 2), (4.0, 0), (2.0, 0), (2.0, 1), (2.0, 2), (3.0, 0),
        (3.0, 1), (2.5, 1), (2.5, 0), (2.5, 2)]  # fmt: skip
    assert len(calls) == fewest_trials(problem) == 12 < 3 * len(outcome.threshold.evaluations)
    assert [r.spec for r in outcome.records] == calls


def test_a_serial_campaign_runs_the_fewest_trials():
    calls = []

    def counting(spec):
        calls.append(spec)
        return seeded_trial(spec)

    rng = random.Random(3)
    problems = [seeded_problem(f"p{k}", tuple(round(rng.uniform(0.2, 3.8), 3) for _ in range(3)))
                for k in range(8)]  # fmt: skip
    outcomes = Campaign(LocalExecutor(1), counting, progress=False).bisect(problems)
    assert [o.threshold for o in outcomes] == [sequential_threshold(p) for p in problems]
    levels = sum(len(o.threshold.evaluations) for o in outcomes)
    assert len(calls) == sum(fewest_trials(p) for p in problems) < 3 * levels


def test_two_workers_and_many_searches_waste_no_trial():
    # Twelve searches on two workers: a worker only ever runs a trial its level needs, so
    # the trials run are the fewest the documented seed order allows, and all are used.
    ex = ScriptedExecutor(2)
    problems = [seeded_problem(f"p{k}", (3.9, 2.6, 3.3), tol=0.5) for k in range(12)]
    outcomes = Campaign(ex, seeded_trial, progress=False).bisect(problems)
    assert [o.threshold for o in outcomes] == [sequential_threshold(p) for p in problems]
    assert ex.peak == 2 and all(len(specs) == 2 for specs in ex.in_flight[:-1])
    assert len(ex.runs) == len(ex.submitted) == sum(fewest_trials(p) for p in problems) == 144
    assert Counter(r.spec for o in outcomes for r in o.records) == Counter(ex.runs)


def test_few_searches_on_many_workers_run_seeds_of_a_level_together():
    ex = ScriptedExecutor(8)
    problem = seeded_problem("p", (3.9, 2.6, 3.3), tol=0.5)
    (outcome,) = Campaign(ex, seeded_trial, progress=False).bisect([problem])
    assert outcome.threshold == sequential_threshold(problem)
    first = ex.in_flight[0]
    assert sorted(s.seed for s in first) == [0, 1, 2]
    assert {s.param("value") for s in first} == {0.0}
    # four searches fill all eight workers at once
    ex = ScriptedExecutor(8)
    problems = [seeded_problem(f"p{k}", (3.9, 2.6, 3.3), tol=0.5) for k in range(4)]
    outcomes = Campaign(ex, seeded_trial, progress=False).bisect(problems)
    assert [o.threshold for o in outcomes] == [sequential_threshold(p) for p in problems]
    assert len(ex.in_flight[0]) == 8
