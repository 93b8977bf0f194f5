"""The report's statistics for few seeds (``reporting.aggregate``): IQM, mean and the
probability of improvement with stratified-bootstrap intervals, performance profiles, and
what the report prints with fewer than 5 seeds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sacrl.reporting import aggregate as agg
from sacrl.reporting import stats

# two envs (tasks), three runs each: small enough to enumerate every stratified resample
TABLE = [np.array([1.0, 4.0, 9.0]), np.array([2.0, 3.0, 10.0])]


def test_iqm_of_the_pooled_runs_is_the_mean_of_their_middle_half():
    # six runs pooled: 1 2 3 4 9 10, a quarter (1) cut at each end -> (2 + 3 + 4 + 9) / 4
    assert agg.pooled(agg.iqm)(*TABLE) == pytest.approx(4.5)
    assert agg.pooled(agg.mean)(*TABLE) == pytest.approx(29 / 6)


def test_the_iqm_interval_matches_the_exact_stratified_bootstrap_by_hand():
    # every resample: three runs drawn with replacement within each env (27 x 27 of them,
    # equally likely), pooled, IQM taken; the interval is that distribution's 2.5-97.5%
    exact = []
    for a in itertools.product(TABLE[0], repeat=3):
        for b in itertools.product(TABLE[1], repeat=3):
            pool = np.sort(np.concatenate([a, b]))
            exact.append(pool[1:5].mean())
    exact = np.asarray(exact)
    low, high = agg.stratified_ci(TABLE, agg.pooled(agg.iqm), resamples=20000)
    # a sampled quantile of a discrete distribution: within the exact 2-3% and 97-98%
    assert np.quantile(exact, 0.02) <= low <= np.quantile(exact, 0.03)
    assert np.quantile(exact, 0.97) <= high <= np.quantile(exact, 0.98)
    assert agg.stratified_ci(TABLE, agg.pooled(agg.iqm)) == agg.stratified_ci(
        TABLE, agg.pooled(agg.iqm))  # seeded: the same report twice  # fmt: skip


def test_probability_of_improvement_counts_pairs_and_half_the_ties():
    x, y = np.array([1.0, 2.0, 3.0]), np.array([2.0, 2.0, 0.0])
    # x=1 beats 0; x=2 ties 2, 2 and beats 0; x=3 beats all three: (1 + 2 + 3) / 9
    assert agg.improvement(x, y) == pytest.approx(6 / 9)
    assert agg.improvement(x, y, y, x) == pytest.approx((6 / 9 + 3 / 9) / 2)  # two envs


def test_performance_profile_is_the_share_of_runs_above_tau_averaged_over_envs():
    taus = np.array([0.0, 2.5, 5.0])
    got = agg.profile([np.array([1.0, 3.0]), np.array([4.0, 6.0, 8.0, 9.0])], taus)
    assert got == pytest.approx([(1 + 1) / 2, (0.5 + 1) / 2, (0 + 0.75) / 2])


def test_envs_are_min_max_normalised_before_pooling():
    b = {"m": np.array([-4.0, -2.0]), "n": np.array([-3.0])}
    out = agg.normalised({"a": {"m": np.array([0.0, 10.0])}, "b": b})
    assert out["a"]["m"] == pytest.approx([0, 1]) and out["b"]["n"] == pytest.approx([0.5])


def test_with_fewer_than_five_seeds_the_summary_gives_the_range_not_an_interval():
    few = stats.summary([1.0, 5.0, 3.0])
    assert few["interval"] == "range" and (few["ci_low"], few["ci_high"]) == (1.0, 5.0)
    assert stats.cell(few) == "3.0, range [1.0, 5.0] (n=3)"
    five = stats.summary([1.0, 5.0, 3.0, 2.0, 4.0])
    assert five["interval"] == "95% CI" and 1.0 < five["ci_low"] < 3.0 < five["ci_high"] < 5.0
    assert agg.few_seeds([np.ones(3)]) and not agg.few_seeds([np.ones(5), np.ones(6)])


def test_the_report_gives_intervals_with_five_seeds_and_says_why_not_with_three(tmp_path):
    from sacrl.report import make_report
    from tests.test_report import write_run

    for s, ret in enumerate([10.0, 30.0, 20.0, 50.0, 40.0]):  # sac: five seeds
        write_run(tmp_path / "runs" / f"sac{s}", s, [(100, ret / 2), (200, ret)])
    for s, ret in enumerate([5.0, 25.0, 15.0]):  # td3: three
        write_run(tmp_path / "runs" / f"td3{s}", s, [(100, ret), (200, ret)], algo="td3")
    record = make_report([tmp_path / "runs"], tmp_path / "out")
    by = {r["method"]: r for r in record["aggregate"]}
    assert by["sac"]["iqm"] == pytest.approx(30.0)  # 20 30 40 of 10..50
    low, high = by["sac"]["iqm_ci"]
    assert 10.0 <= low < 30.0 < high <= 50.0
    assert by["td3"]["few_seeds"] and by["td3"]["iqm_ci"] is None
    p = {(r["x"], r["y"]): r["p"] for r in record["improvement"]}
    # sac's 10 30 20 50 40 against td3's 5 25 15: 1 + 3 + 2 + 3 + 3 of 15 pairs
    assert p["sac", "td3"] == pytest.approx(12 / 15) and p["td3", "sac"] == pytest.approx(3 / 15)
    text = (tmp_path / "out" / "report.md").read_text()
    assert "not given (< 5 runs in an env)" in text and "range [5.00, 25.00]" in text
    assert (tmp_path / "out" / "performance_profile.png").exists()
