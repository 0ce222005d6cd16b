"""bench.stats: the statistics every benchmark reports with (pure, no timing)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from bench import stats


def test_percentile_is_numpys_linear_interpolation() -> None:
    rng = random.Random(7)
    xs = [rng.uniform(-5.0, 50.0) for _ in range(37)]
    for q in (0.0, 1.0, 25.0, 50.0, 73.5, 99.0, 100.0):
        assert stats.percentile(xs, q) == pytest.approx(float(np.percentile(xs, q)), abs=1e-12)


def test_median_of_odd_and_even_counts() -> None:
    assert stats.median([3.0, 1.0, 2.0]) == 2.0
    assert stats.median([4.0, 1.0, 3.0, 2.0]) == 2.5
    assert stats.median([7]) == 7.0


@pytest.mark.parametrize(("xs", "q", "message"), [
    ([], 50.0, "no samples"),
    ([1.0, math.nan], 50.0, "NaN"),
    ([1.0], 101.0, r"outside \[0, 100\]"),
])
def test_percentile_refuses_bad_input_naming_it(xs: list[float], q: float,
                                                message: str) -> None:
    with pytest.raises(ValueError, match=message):
        stats.percentile(xs, q)


def test_summarize_gives_median_range_quartiles_and_spread() -> None:
    s = stats.summarize([4.0, 1.0, 3.0, 2.0])
    assert (s.n, s.median, s.mean, s.min, s.max) == (4, 2.5, 2.5, 1.0, 4.0)
    assert (s.p25, s.p75) == (1.75, 3.25)
    assert s.stdev == pytest.approx(math.sqrt(5.0 / 3.0))
    assert s.sem == pytest.approx(math.sqrt(5.0 / 3.0) / 2.0)


def test_one_sample_has_no_spread_and_writes_none() -> None:
    s = stats.summarize([5.0])
    assert math.isnan(s.stdev) and math.isnan(s.sem)
    d = s.as_dict()
    assert d["stdev"] is None and d["sem"] is None and d["median"] == 5.0


def test_lateness_in_microseconds_and_missed_over_all_periods() -> None:
    m = stats.lateness([0.0001, 0.0003, 0.0002], missed=1)
    assert m["lateness_p50_us"] == pytest.approx(200.0)
    assert m["lateness_max_us"] == pytest.approx(300.0)
    assert m["lateness_p99_us"] == pytest.approx(298.0)
    assert m["missed"] == 1 and m["missed_fraction"] == 0.25
    with pytest.raises(ValueError, match="missed = -1"):
        stats.lateness([0.001], missed=-1)


def test_paired_ratios_and_differences_per_repeat() -> None:
    assert stats.paired_ratios([4.0, 9.0], [2.0, 3.0]) == [2.0, 3.0]
    assert stats.paired_differences([4.0, 9.0], [2.0, 3.0]) == [2.0, 6.0]
    with pytest.raises(ValueError, match="side by side"):
        stats.paired_ratios([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="denominator sample is 0"):
        stats.paired_ratios([1.0], [0.0])


def test_binomial_tail_edges() -> None:
    assert stats.binomial_tail(5, 0, 0.3) == pytest.approx(1.0)
    assert stats.binomial_tail(3, 3, 0.5) == pytest.approx(0.125)
    assert stats.binomial_tail(3, 4, 0.5) == 0.0
    with pytest.raises(ValueError, match=r"p = 1\.5"):
        stats.binomial_tail(3, 1, 1.5)


@pytest.mark.parametrize(("n", "k", "p", "chance"), [
    (18, 9, 1 / 3, 0.108), (24, 12, 1 / 3, 0.068), (42, 20, 1 / 3, 0.038), (42, 29, 0.5, 0.010),
])
def test_binomial_tail_gives_the_chances_the_live_view_figures_quote(
        n: int, k: int, p: float, chance: float) -> None:
    assert round(stats.binomial_tail(n, k, p), 3) == chance


def test_sign_test_counts_zero_as_not_positive() -> None:
    pos, n, chance = stats.sign_test([1.0, 0.0, 2.0, -1.0])
    assert (pos, n) == (2, 4)
    assert chance == pytest.approx(11 / 16)


def test_aa_control_against_both_runs_without() -> None:
    aa = stats.aa_control(without=[10.0, 10.0, 10.0], again=[12.0, 8.0, 10.0],
                          case=[13.0, 9.0, 11.0])
    assert aa.n == 3
    assert aa.aa_abs_diff == [2.0, 2.0, 0.0]
    assert aa.minus_mean_without == [2.0, 0.0, 1.0]
    assert aa.above_both == 2  # 13 > 12, 9 < 10, 11 > 10
    assert aa.above_both_chance == pytest.approx(7 / 27)
    assert aa.positive == 2
    assert aa.sign_chance == pytest.approx(0.5)


def test_aa_control_needs_all_three_runs_of_every_repeat() -> None:
    with pytest.raises(ValueError, match="every repeat needs all three runs"):
        stats.aa_control([1.0, 2.0], [1.0, 2.0], [1.0])


def test_count_at_most() -> None:
    assert stats.count_at_most([100.0, 500.0, 501.0], 500.0) == 2
