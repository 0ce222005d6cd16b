"""Paired statistics of saved tools/bench_rerun.py --control outputs, per run and pooled.

    .venv/bin/python tools/bench_pool.py docs/bench/live_view_copies_run1.txt \
        docs/bench/live_view_copies_run2.txt

bench_rerun prints, per repeat, a table row with the runs without the view (twice, an A/A
control) and the view case: missed deadlines, executor CPU per period (rounded to 1 us) and
M_e; and one line per run with the tick lateness. This reads those, so figures that need more
than one run (pooled over runs) come from a command too. Per repeat the view case is compared
with the mean of both runs without it (less noisy than either alone), from the table's rounded
values. Printed per file and pooled: the median and mean (± standard error) of that
difference, how many repeats were above it (one-sided sign test), how many were above both
runs without it (binomial tail, p = 1/3, as bench_rerun), the A/A spread, and the medians of
missed deadlines and tick lateness p50/p99 without and with the view.
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import sys
from pathlib import Path

ROW = re.compile(r"^\| (\d+) \| (.+) \|$")
CELL = re.compile(r"([\d.]+) %, (\d+) us, ([\d.]+) deg")
RUN = re.compile(r"^\[\d+\] realtime .*tick lateness p50 (\d+) us, p99 (\d+) us.*"
                 r"missed deadlines \d+ \(([\d.]+) %\)")


def read(path: Path) -> dict[str, list[float]]:
    """Per repeat: the view minus the mean of both without, the A/A difference, the above-both
    flag; per run line: lateness and missed deadlines without and with the view."""
    out: dict[str, list[float]] = {k: [] for k in (
        "diff", "aa", "above", "missed_without", "missed_with", "p50_without", "p50_with",
        "p99_without", "p99_with")}
    for line in path.read_text(encoding="utf-8").splitlines():
        if (m := ROW.match(line)) is not None:
            cells = CELL.findall(m.group(2))
            if len(cells) != 3:
                raise ValueError(f"{path}: a table row without three cases (run it with "
                                 f"--control and one view case): {line!r}")
            w1, w2, v = (float(c[1]) for c in cells)
            out["diff"].append(v - (w1 + w2) / 2)
            out["aa"].append(abs(w2 - w1))
            out["above"].append(float(v > max(w1, w2)))
        elif (r := RUN.match(line)) is not None:
            side = "with" if "with rerun_view" in line else "without"
            out[f"p50_{side}"].append(float(r.group(1)))
            out[f"p99_{side}"].append(float(r.group(2)))
            out[f"missed_{side}"].append(float(r.group(3)))
    if not out["diff"]:
        raise ValueError(f"{path}: no per-repeat table of tools/bench_rerun.py --control")
    return out


def tail(n: int, k: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p)."""
    return sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k, n + 1))


def summary(label: str, d: dict[str, list[float]]) -> str:
    diff, n = d["diff"], len(d["diff"])
    pos, above = sum(x > 0 for x in diff), int(sum(d["above"]))
    se = statistics.stdev(diff) / math.sqrt(n) if n > 1 else math.nan
    med = statistics.median
    return (f"{label}: {n} repeats; view minus the mean of both runs without: median "
            f"{med(diff):+.1f} us, mean {statistics.mean(diff):+.1f} +- {se:.1f} us (s.e.); "
            f"positive in {pos} of {n} (sign test, one-sided: {tail(n, pos, 0.5):.3f}); "
            f"above both runs without in {above} of {n} (chance {tail(n, above, 1 / 3):.3f}); "
            f"A/A |difference| median {med(d['aa']):.1f} us; missed deadlines "
            f"{med(d['missed_without']):.3f} -> {med(d['missed_with']):.3f} %, tick lateness "
            f"p50 {med(d['p50_without']):.1f} -> {med(d['p50_with']):.1f} us, p99 "
            f"{med(d['p99_without']):.1f} -> {med(d['p99_with']):.1f} us (medians of the runs)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outputs", nargs="+", type=Path, help="saved bench_rerun --control outputs")
    args = ap.parse_args(argv)
    try:
        runs = [(str(p), read(p)) for p in args.outputs]
    except (OSError, ValueError) as exc:
        print(f"bench_pool: {exc}", file=sys.stderr)
        return 2
    for label, d in runs:
        print(summary(label, d))
    if len(runs) > 1:
        pooled = {k: [x for _, d in runs for x in d[k]] for k in runs[0][1]}
        print(summary("pooled", pooled))
    return 0


if __name__ == "__main__":
    sys.exit(main())
