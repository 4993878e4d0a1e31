"""Campaign runner: local processes and a Dask LocalCluster through the same code path."""

from __future__ import annotations

import math
import pickle

import pytest

from naogait.errors import InvalidInput
from naogait.experiments.campaign import BisectionProblem, Campaign, probe_trial, run_trial
from naogait.experiments.executors import DaskExecutor, LocalExecutor, make_executor
from naogait.experiments.metrics import bisect_threshold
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
