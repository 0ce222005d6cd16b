"""Paired statistics of saved live-view benchmark results, per run and pooled. An analysis.

    .venv/bin/python -m bench.analysis.live_view_pool out/bench/live-view.json [more.json ...]

Reads results of ``bench.live_view --view process --control`` with one view case: the result
files it writes (``*.json``, exact values), or its printed output saved as text (a table row
per repeat with the runs without the view, twice, and the view case: missed deadlines,
executor CPU per period rounded to 1 us, M_e; and one line per run with the tick lateness), so
that figures that need more than one run (pooled over runs) come from a command too. Per
repeat the view case is compared with the mean of both runs without it (less noisy than either
alone; bench.stats.aa_control). Printed per input and pooled: the median and mean (± standard
error) of that difference, how many repeats were above it (one-sided sign test), how many were
above both runs without it (binomial tail, p = 1/3), the A/A spread, and the medians of missed
deadlines and tick lateness p50/p99 without and with the view.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from bench import stats
from bench.result import load

ROW = re.compile(r"^\| (\d+) \| (.+) \|$")
CELL = re.compile(r"([\d.]+) %, (\d+) us, ([\d.]+) deg")
RUN = re.compile(r"^\[\d+\] realtime .*tick lateness p50 (\d+) us, p99 (\d+) us.*"
                 r"missed deadlines \d+ \(([\d.]+) %\)")
KEYS = ("without", "again", "view", "missed_without", "missed_with", "p50_without",
        "p50_with", "p99_without", "p99_with")


def read_text(path: Path) -> dict[str, list[float]]:
    """The printed output of a --control run, read back.

    Per repeat the three runs' executor CPU per period (without, again, view); per run line
    the lateness and missed deadlines.
    """
    out: dict[str, list[float]] = {k: [] for k in KEYS}
    for line in path.read_text(encoding="utf-8").splitlines():
        if (m := ROW.match(line)) is not None:
            cells = CELL.findall(m.group(2))
            if len(cells) != 3:
                raise ValueError(f"{path}: a table row without three cases (run it with "
                                 f"--control and one view case): {line!r}")
            for key, c in zip(("without", "again", "view"), cells, strict=True):
                out[key].append(float(c[1]))
        elif (r := RUN.match(line)) is not None:
            side = "with" if "with rerun_view" in line else "without"
            out[f"p50_{side}"].append(float(r.group(1)))
            out[f"p99_{side}"].append(float(r.group(2)))
            out[f"missed_{side}"].append(float(r.group(3)))
    if not out["view"]:
        raise ValueError(f"{path}: no per-repeat table of bench.live_view --control")
    return out


def read_json(path: Path) -> dict[str, list[float]]:
    """The same from a result file of ``bench.live_view --view process --control``."""
    r = load(path)
    runs = r.raw.get("runs") or {}
    views = [label for label in runs if label.startswith("view reads")]
    if r.benchmark != "live-view" or "without, again" not in runs or len(views) != 1:
        raise ValueError(f"{path}: not a live-view result with --control and one view case "
                         f"(benchmark {r.benchmark!r}, cases {list(runs)})")
    w, a, v = runs["without"], runs["without, again"], runs[views[0]]
    out: dict[str, list[float]] = {
        "without": [m["executor_cpu_us_per_period"] for m in w],
        "again": [m["executor_cpu_us_per_period"] for m in a],
        "view": [m["executor_cpu_us_per_period"] for m in v]}
    for side, ms in (("without", w + a), ("with", v)):
        out[f"missed_{side}"] = [100 * m["missed_fraction"] for m in ms]
        out[f"p50_{side}"] = [m["tick_lateness_p50_us"] for m in ms]
        out[f"p99_{side}"] = [m["tick_lateness_p99_us"] for m in ms]
    return out


def read(path: Path) -> dict[str, list[float]]:
    """A result file (``.json``) or a saved printed output (anything else)."""
    return read_json(path) if path.suffix == ".json" else read_text(path)


def summary(label: str, d: dict[str, list[float]]) -> str:
    """One line of paired and A/A figures of ``d`` (see the module docstring)."""
    aa = stats.aa_control(d["without"], d["again"], d["view"])
    diff, n = aa.minus_mean_without, aa.n
    sem = stats.summarize(diff).sem
    med = stats.median
    return (f"{label}: {n} repeats; view minus the mean of both runs without: median "
            f"{med(diff):+.1f} us, mean {stats.mean(diff):+.1f} +- "
            f"{sem:.1f} us (s.e.); "
            f"positive in {aa.positive} of {n} (sign test, one-sided: {aa.sign_chance:.3f}); "
            f"above both runs without in {aa.above_both} of {n} (chance "
            f"{aa.above_both_chance:.3f}); A/A |difference| median {med(aa.aa_abs_diff):.1f} us; "
            f"missed deadlines {med(d['missed_without']):.3f} -> {med(d['missed_with']):.3f} %, "
            f"tick lateness p50 {med(d['p50_without']):.1f} -> {med(d['p50_with']):.1f} us, "
            f"p99 {med(d['p99_without']):.1f} -> {med(d['p99_with']):.1f} us (medians of the "
            f"runs)")


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring. Exit status 2 on an unreadable input."""
    ap = argparse.ArgumentParser(prog="python -m bench.analysis.live_view_pool",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("outputs", nargs="+", type=Path,
                    help="live-view result files (.json) or saved printed outputs")
    args = ap.parse_args(argv)
    try:
        runs = [(str(p), read(p)) for p in args.outputs]
    except (OSError, ValueError, KeyError) as exc:
        print(f"bench.analysis.live_view_pool: {exc}", file=sys.stderr)
        return 2
    for label, d in runs:
        print(summary(label, d))
    if len(runs) > 1:
        pooled = {k: [x for _, d in runs for x in d[k]] for k in KEYS}
        print(summary("pooled", pooled))
    return 0


if __name__ == "__main__":
    sys.exit(main())
