"""The statistics every benchmark reports with: pure functions of lists of numbers, no timing.

- ``percentile`` / ``median``: linear interpolation between the closest ranks (numpy's default,
  ``numpy.percentile(..., method="linear")``), so a p99 means the same in every benchmark.
- ``summarize``: median, mean, range, quartiles, standard deviation and standard error of one
  figure's samples (one sample per repeat, trial or run).
- ``lateness``: p50/p99/max of a list of lateness values and the missed-period fraction, the
  figures of every timer and loop measured here.
- ``paired_ratios`` / ``paired_differences``: two figures measured side by side, repeat by
  repeat (e.g. the in-process bus against DDS in the same repeat), compared per repeat.
- ``binomial_tail``, ``sign_test`` and ``aa_control``: how far a case differs from runs without
  it, judged against an A/A control (two runs of the same setup in every repeat): with no
  effect, a case is above both runs without it in one repeat of three by chance.

Every function refuses empty or mismatched input with one message that names the argument and
what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

__all__ = [
    "AAControl",
    "Summary",
    "aa_control",
    "binomial_tail",
    "count_at_most",
    "lateness",
    "mean",
    "median",
    "paired_differences",
    "paired_ratios",
    "percentile",
    "sign_test",
    "summarize",
]


def _values(xs: Sequence[float], what: str) -> list[float]:
    """``xs`` as floats; refuses an empty sequence and NaN (a sample that was not measured)."""
    vals = [float(x) for x in xs]
    if not vals:
        raise ValueError(f"{what}: no samples (need at least one number)")
    if any(math.isnan(v) for v in vals):
        raise ValueError(f"{what}: a sample is NaN (every sample must be a number)")
    return vals


def percentile(xs: Sequence[float], q: float) -> float:
    """The ``q``-th percentile (0-100) of ``xs``, linear between the closest ranks."""
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"percentile: q = {q} is outside [0, 100]")
    vals = sorted(_values(xs, "percentile"))
    pos = (len(vals) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(vals) - 1)
    return vals[lo] + (vals[hi] - vals[lo]) * (pos - lo)


def median(xs: Sequence[float]) -> float:
    """The median of ``xs`` (the mean of the two middle samples for an even count)."""
    return percentile(xs, 50.0)


def mean(xs: Sequence[float]) -> float:
    """The arithmetic mean of ``xs``."""
    vals = _values(xs, "mean")
    return math.fsum(vals) / len(vals)


@dataclass(frozen=True)
class Summary:
    """One figure's samples summarised (units as the samples').

    Attributes:
        n: Number of samples.
        median: Median (the figure's value).
        mean: Arithmetic mean.
        min: Smallest sample.
        max: Largest sample.
        p25: First quartile.
        p75: Third quartile.
        stdev: Sample standard deviation (n - 1); NaN for one sample.
        sem: Standard error of the mean, stdev / sqrt(n); NaN for one sample.
    """

    n: int
    median: float
    mean: float
    min: float
    max: float
    p25: float
    p75: float
    stdev: float
    sem: float

    def as_dict(self) -> dict[str, float | int | None]:
        """The fields as a JSON-ready dict (NaN as None)."""
        return {k: (None if isinstance(v, float) and math.isnan(v) else v)
                for k, v in asdict(self).items()}


def summarize(xs: Sequence[float]) -> Summary:
    """Median, mean, range, quartiles, standard deviation and standard error of ``xs``."""
    vals = _values(xs, "summarize")
    n = len(vals)
    m = math.fsum(vals) / n
    sd = math.sqrt(math.fsum((v - m) ** 2 for v in vals) / (n - 1)) if n > 1 else math.nan
    return Summary(n=n, median=median(vals), mean=m, min=min(vals), max=max(vals),
                   p25=percentile(vals, 25.0), p75=percentile(vals, 75.0), stdev=sd,
                   sem=sd / math.sqrt(n) if n > 1 else math.nan)


def lateness(late_s: Sequence[float], missed: int) -> dict[str, float | int]:
    """Lateness p50/p99/max (µs) of the ticks that came, and the periods missed.

    Args:
        late_s: Lateness of each tick after its period boundary (s).
        missed: Periods without a tick.

    Returns:
        ``lateness_p50_us``, ``lateness_p99_us``, ``lateness_max_us``, ``missed`` and
        ``missed_fraction`` (missed over ticks plus missed).
    """
    if missed < 0:
        raise ValueError(f"lateness: missed = {missed} must be >= 0")
    vals = _values(late_s, "lateness")
    return {"lateness_p50_us": percentile(vals, 50.0) * 1e6,
            "lateness_p99_us": percentile(vals, 99.0) * 1e6,
            "lateness_max_us": max(vals) * 1e6,
            "missed": missed, "missed_fraction": missed / (len(vals) + missed)}


def _pairs(a: Sequence[float], b: Sequence[float], what: str) -> list[tuple[float, float]]:
    va, vb = _values(a, what), _values(b, what)
    if len(va) != len(vb):
        raise ValueError(f"{what}: {len(va)} and {len(vb)} samples; measured side by side, "
                         f"both need one sample per repeat")
    return list(zip(va, vb, strict=True))


def paired_ratios(num: Sequence[float], den: Sequence[float]) -> list[float]:
    """``num[i] / den[i]`` per repeat: two figures measured side by side, compared."""
    pairs = _pairs(num, den, "paired_ratios")
    if any(d == 0.0 for _, d in pairs):
        raise ValueError("paired_ratios: a denominator sample is 0 (need non-zero samples)")
    return [x / d for x, d in pairs]


def paired_differences(a: Sequence[float], b: Sequence[float]) -> list[float]:
    """``a[i] - b[i]`` per repeat: two figures measured side by side, compared."""
    return [x - y for x, y in _pairs(a, b, "paired_differences")]


def binomial_tail(n: int, k: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p): the chance of ``k`` or more of ``n`` by chance alone."""
    if n < 0 or not 0.0 <= p <= 1.0:
        raise ValueError(f"binomial_tail: n = {n} must be >= 0 and p = {p} in [0, 1]")
    k = max(k, 0)
    return math.fsum(math.comb(n, i) * p ** i * (1.0 - p) ** (n - i) for i in range(k, n + 1))


def sign_test(diffs: Sequence[float]) -> tuple[int, int, float]:
    """One-sided sign test of paired differences: (positive, n, chance of that many or more).

    A difference of exactly 0 counts as not positive (the test stays conservative).
    """
    vals = _values(diffs, "sign_test")
    pos = sum(1 for d in vals if d > 0.0)
    return pos, len(vals), binomial_tail(len(vals), pos, 0.5)


def count_at_most(xs: Sequence[float], limit: float) -> int:
    """How many samples of ``xs`` are at most ``limit`` (e.g. trials within one period)."""
    return sum(1 for x in _values(xs, "count_at_most") if x <= limit)


@dataclass(frozen=True)
class AAControl:
    """A case against two runs without it in every repeat (an A/A control).

    Attributes:
        aa_abs_diff: Per repeat, |again - without|: how far two runs of the same setup differ.
        minus_mean_without: Per repeat, case - (without + again) / 2.
        above_both: Repeats in which the case was above both runs without it.
        above_both_chance: The chance of ``above_both`` or more with no effect (one in three
            a repeat: the three runs' order is then chance).
        positive: Repeats with ``minus_mean_without`` > 0.
        sign_chance: The chance of ``positive`` or more with no effect (one-sided sign test).
    """

    aa_abs_diff: list[float]
    minus_mean_without: list[float]
    above_both: int
    above_both_chance: float
    positive: int
    sign_chance: float

    @property
    def n(self) -> int:
        """Number of repeats."""
        return len(self.minus_mean_without)


def aa_control(without: Sequence[float], again: Sequence[float],
               case: Sequence[float]) -> AAControl:
    """Compare ``case`` with the two runs without it of each repeat (all three per repeat)."""
    w, a = _pairs(without, again, "aa_control"), _values(case, "aa_control")
    if len(a) != len(w):
        raise ValueError(f"aa_control: {len(w)} repeats without and {len(a)} with the case; "
                         f"every repeat needs all three runs")
    aa = [abs(y - x) for x, y in w]
    diff = [c - (x + y) / 2.0 for (x, y), c in zip(w, a, strict=True)]
    above = sum(1 for (x, y), c in zip(w, a, strict=True) if c > max(x, y))
    pos, n, sign_p = sign_test(diff)
    return AAControl(aa_abs_diff=aa, minus_mean_without=diff, above_both=above,
                     above_both_chance=binomial_tail(n, above, 1.0 / 3.0), positive=pos,
                     sign_chance=sign_p)
