"""One benchmark's result: its figures against their targets, written as out/bench/<name>.json.

A benchmark makes a `Record`, adds each figure with its raw samples (one per repeat, trial or
run) and any raw detail, and calls `Record.finish`: that prints every figure beside its target
and writes the JSON file. The file holds the machine's facts (bench.machine), the command line,
the benchmark's parameters, the raw samples, each figure's summary (bench.stats: median,
range, quartiles, spread) and, for each figure, its target (bench.catalog) and whether it is
met. `load` reads such a file back (bench.results_md turns them into docs/RESULTS.md).

Layout of the file (``format`` names it)::

    {"format": "boom-bench-result/1", "benchmark": "graph", "title": "...",
     "command": ".venv/bin/python -m bench.graph --quick", "argv": [...], "quick": true,
     "parameters": {...}, "machine": {...}, "machine_end": {"load_avg": "..."},
     "started_utc": "...", "wall_s": 81.2,
     "figures": [{"key": "lockstep_bus", "label": "...", "unit": "periods/s",
                  "samples": [...], "summary": {"n": 3, "median": ..., ...},
                  "target": {"op": ">=", "value": 3000.0, ...} or null,
                  "met": true, false or null (no target)}],
     "raw": {...}}
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench import catalog, machine, stats
from bench.catalog import Target

__all__ = ["FORMAT", "Figure", "Record", "Result", "add_common_args", "fmt", "load",
           "measured_text", "parse", "parser", "target_text"]

FORMAT = "boom-bench-result/1"
"""The ``format`` of a result file this module writes and reads."""

DEFAULT_OUT = machine.ROOT / "out" / "bench"


def add_common_args(ap: argparse.ArgumentParser) -> None:
    """The options every benchmark takes: ``--quick``, ``--out``, ``--fail-on-miss``."""
    ap.add_argument("--quick", action="store_true",
                    help="a short run (overrides durations, repeats and trials) that checks the "
                         "benchmark end to end; its figures are no measurement of the targets")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT,
                    help="folder of the result file <name>.json (default out/bench)")
    ap.add_argument("--fail-on-miss", action="store_true",
                    help="exit status 3 when a figure misses its target (default: 0 when the "
                         "benchmark ran)")


def parser(module: str, doc: str) -> argparse.ArgumentParser:
    """A benchmark's command line: ``python -m <module>``, with the options every one takes.

    The description is the first paragraph of ``doc``; the options are `add_common_args`'.
    """
    ap = argparse.ArgumentParser(prog=f"python -m {module}", description=doc.split("\n\n")[0])
    add_common_args(ap)
    return ap


def parse(ap: argparse.ArgumentParser, argv: Sequence[str] | None,
          quick: Mapping[str, Any]) -> tuple[argparse.Namespace, list[str]]:
    """Parse ``argv`` (default: this process's); with ``--quick`` the ``quick`` values win.

    Returns the arguments and the argv parsed (for the result's command line).
    """
    given = list(sys.argv[1:] if argv is None else argv)
    args = ap.parse_args(given)
    if args.quick:
        for name, value in quick.items():
            setattr(args, name, value)
    return args, given


@dataclass
class Figure:
    """One figure: its raw samples and what they are measured against.

    Args:
        key: Identifier (unique within the result; the catalog's targets use it).
        label: What it is, for people.
        unit: Unit of the samples (``periods/s``, ``µs``, ``%``, ...).
        samples: Raw samples, one per repeat, trial or run.
        target: What it is measured against; None: reported.
    """

    key: str
    label: str
    unit: str
    samples: list[float]
    target: Target | None = None

    @property
    def summary(self) -> stats.Summary:
        """The samples summarised (bench.stats.summarize)."""
        return stats.summarize(self.samples)

    def statistic(self) -> float:
        """The statistic the target compares (the median without a target)."""
        s = self.summary
        on = self.target.on if self.target is not None else "median"
        return {"median": s.median, "max": s.max, "min": s.min}[on]


def evaluate(figures: Sequence[Figure]) -> dict[str, bool | None]:
    """Per figure key: target met (True/False), or None for a figure without a target."""
    by_key = {f.key: f for f in figures}
    out: dict[str, bool | None] = {}
    for f in figures:
        if f.target is None:
            out[f.key] = None
            continue
        ref = f.target.ref
        if ref is not None and ref not in by_key:
            raise ValueError(f"figure {f.key!r}: its target refers to {ref!r}, which is not a "
                             f"figure of this result (there are: {', '.join(by_key)})")
        out[f.key] = f.target.met(f.statistic(),
                                  by_key[ref].summary.median if ref is not None else None)
    return out


def fmt(x: float) -> str:
    """A number as the tables print it: whole numbers whole, others to about 3 digits."""
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    a = abs(x)
    d = 0 if a >= 100 else 1 if a >= 10 else 2 if a >= 1 else min(6, 2 - math.floor(
        math.log10(a)))
    return f"{x:.{d}f}"


def _with_unit(value: str, unit: str) -> str:
    return f"{value} {unit}".strip()


def measured_text(f: Figure) -> str:
    """``median 4356 periods/s (4170–4397, n 3)``, or ``4356 periods/s`` for one sample."""
    s = f.summary
    if s.n == 1:
        return _with_unit(fmt(s.median), f.unit)
    return (f"median {_with_unit(fmt(s.median), f.unit)} ({fmt(s.min)}–{fmt(s.max)}, "
            f"n {s.n})")


def target_text(f: Figure, figures: Sequence[Figure] = ()) -> str:
    """``≥ 3000 periods/s (1.5x real time)``, ``max ≤ 500 µs``, or ``reported``."""
    t = f.target
    if t is None:
        return "reported"
    ref = next((g for g in figures if g.key == t.ref), None) if t.ref is not None else None
    text = t.text(f"{ref.label} ({_with_unit(fmt(ref.summary.median), ref.unit)})"
                  if ref is not None else "")
    return text + (f" ({t.note})" if t.note else "")


def verdict(met: bool | None) -> str:
    """``met``, ``missed`` or ``reported``."""
    return "reported" if met is None else "met" if met else "missed"


def _clean(v: Any) -> Any:
    """JSON-ready: NaN and infinities as None, tuples and sets as lists, paths as strings."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Mapping):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple | set | frozenset):
        return [_clean(x) for x in (sorted(v) if isinstance(v, set | frozenset) else v)]
    if isinstance(v, Path):
        return str(v)
    return v


def command_line(module: str, argv: Sequence[str]) -> str:
    """The command as typed from the repository: ``.venv/bin/python -m <module> <argv>``."""
    exe = Path(sys.executable)
    try:
        shown = str(exe.relative_to(machine.ROOT))
    except ValueError:
        shown = "python"
    return shlex.join([shown, "-m", module, *argv])


class Record:
    """A benchmark's result being measured (see the module docstring).

    Args:
        name: The benchmark (bench.catalog); its targets are looked up by figure key.
        module: The module that measures (for the command line).
        argv: Its command-line arguments.
        args: The parsed arguments (``quick`` and the parameters are read from them).
    """

    def __init__(self, name: str, module: str, argv: Sequence[str],
                 args: argparse.Namespace) -> None:
        self.benchmark = catalog.benchmark(name)
        self.module = module
        self.argv = list(argv)
        self.quick = bool(getattr(args, "quick", False))
        self.parameters = {k: v for k, v in vars(args).items() if k not in ("out",)}
        self.figures: list[Figure] = []
        self.raw: dict[str, Any] = {}
        self.machine = machine.facts()
        self._t0 = time.perf_counter()
        self._started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")

    def add(self, key: str, label: str, unit: str, samples: Sequence[float]) -> Figure:
        """Add a figure (its target from the catalog).

        ValueError for a key used twice, or a unit other than its target's.
        """
        if any(f.key == key for f in self.figures):
            raise ValueError(f"figure {key!r} added twice")
        target = self.benchmark.targets.get(key)
        if target is not None and target.unit and target.unit != unit:
            raise ValueError(f"figure {key!r} in {unit!r}; its target (bench.catalog) is in "
                             f"{target.unit!r}")
        f = Figure(key, label, unit, [float(x) for x in samples], target)
        f.summary  # noqa: B018  (refuses empty or NaN samples now, not at the end)
        self.figures.append(f)
        return f

    def as_dict(self) -> dict[str, Any]:
        """The result file's content."""
        met = evaluate(self.figures)
        content: dict[str, Any] = _clean({
            "format": FORMAT, "benchmark": self.benchmark.name, "title": self.benchmark.title,
            "command": command_line(self.module, self.argv), "argv": self.argv,
            "quick": self.quick, "parameters": self.parameters, "machine": self.machine,
            "machine_end": {"load_avg": machine.load_avg()}, "started_utc": self._started,
            "wall_s": round(time.perf_counter() - self._t0, 3),
            "figures": [{"key": f.key, "label": f.label, "unit": f.unit, "samples": f.samples,
                         "summary": f.summary.as_dict(),
                         "target": f.target.as_dict() if f.target is not None else None,
                         "met": met[f.key]} for f in self.figures],
            "raw": self.raw})
        return content

    def finish(self, out_dir: Path, fail_on_miss: bool = False) -> int:
        """Print the figures beside their targets, write ``<out_dir>/<name>.json``.

        Returns the exit status: 0, or 3 with ``fail_on_miss`` when a target is missed.
        """
        content = self.as_dict()
        print(f"\n{self.benchmark.name}: {self.benchmark.title}"
              + (" (--quick: a check that it runs, no measurement)" if self.quick else ""))
        for line in figure_lines(self.figures):
            print(f"  {line}")
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / f"{self.benchmark.name}.json"
        path.write_text(json.dumps(content, indent=1, allow_nan=False) + "\n",
                        encoding="utf-8")
        print(f"result: {path}", flush=True)
        missed = any(v is False for v in evaluate(self.figures).values())
        return 3 if fail_on_miss and missed else 0


def figure_lines(figures: Sequence[Figure]) -> list[str]:
    """One line per figure: label, measured, target, met/missed/reported."""
    met = evaluate(figures)
    lines = []
    for f in figures:
        v = verdict(met[f.key])
        tail = v if f.target is None else f"target {target_text(f, figures)}: {v}"
        lines.append(f"{f.label}: {measured_text(f)} | {tail}")
    return lines


@dataclass
class Result:
    """A result file read back (`load`)."""

    benchmark: str
    title: str
    command: str
    quick: bool
    machine: dict[str, Any]
    figures: list[Figure]
    met: dict[str, bool | None] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)
    machine_end: dict[str, Any] = field(default_factory=dict)


def from_dict(d: Mapping[str, Any], where: str = "result") -> Result:
    """A result from a file's content; ValueError naming what is wrong and what is expected."""
    if d.get("format") != FORMAT:
        raise ValueError(f"{where}: format {d.get('format')!r}; expected {FORMAT!r} (a file "
                         f"written by bench.result)")
    missing = [k for k in ("benchmark", "title", "command", "machine", "figures") if k not in d]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}")
    figures = []
    for i, g in enumerate(d["figures"]):
        try:
            t = g.get("target")
            figures.append(Figure(str(g["key"]), str(g["label"]), str(g.get("unit", "")),
                                  [float(x) for x in g["samples"]],
                                  Target.from_dict(t) if t is not None else None))
            figures[-1].summary  # noqa: B018  (refuses empty samples here)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: figure {i} ({g.get('key', '?')!r}): {exc}; a figure "
                             f"needs key, label and a non-empty list of numeric samples"
                             ) from None
    try:
        met = evaluate(figures)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return Result(str(d["benchmark"]), str(d["title"]), str(d["command"]),
                  bool(d.get("quick", False)), dict(d["machine"]), figures, met,
                  dict(d.get("raw") or {}), dict(d.get("machine_end") or {}))


def load(path: Path) -> Result:
    """Read a result file; ValueError naming the file and what is wrong."""
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable JSON result file ({exc})") from None
    if not isinstance(d, dict):
        raise ValueError(f"{path}: a JSON object expected, got {type(d).__name__}")
    return from_dict(d, str(path))
