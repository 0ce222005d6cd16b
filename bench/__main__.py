"""The benchmark runner: the standard set, or the benchmarks named, one after another.

    .venv/bin/python -m bench [ARGS ...]              # the standard set (make bench)
    .venv/bin/python -m bench NAME [NAME ...] [ARGS ...]  # those (make bench-<name>)
    .venv/bin/python -m bench --list

Each benchmark runs as its own process, ``python -m <module> <standard args> ARGS``
(bench.catalog), never two at once: later ARGS win over the standard ones (e.g.
``--repeats 5``), and ``--quick`` makes every one a short run that checks it end to end.
Each writes out/bench/<name>.json (``--out`` to change) and prints its figures beside their
targets; at the end one line per benchmark says how it went. Exit status 0 when every one
ran; 1 when one failed; 3 with ``--fail-on-miss`` when one missed a target.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Sequence

from bench import catalog
from bench.machine import ROOT
from bench.result import DEFAULT_OUT, evaluate, load


def _split(argv: Sequence[str]) -> tuple[list[catalog.Benchmark], list[str]]:
    """Leading benchmark names, and the arguments passed on to each."""
    names: list[str] = []
    rest = list(argv)
    while rest and not rest[0].startswith("-"):
        names.append(rest.pop(0))
    chosen = [catalog.benchmark(n) for n in names] if names else catalog.standard_set()
    return chosen, rest


def _listing() -> str:
    lines = []
    for b in catalog.BENCHMARKS:
        lines.append(f"{b.name:20s} {'standard' if b.standard else '        '}  "
                     f"python -m {b.module} {' '.join(b.args)}".rstrip())
        lines.append(f"{'':20s} {b.title}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["--list"], ["-h"], ["--help"]):
        print(__doc__ if argv[0] != "--list" else _listing())
        return 0
    try:
        chosen, rest = _split(argv)
    except ValueError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", default=str(DEFAULT_OUT))
    known, _ = common.parse_known_args(rest)
    outcome: list[tuple[str, str]] = []
    failed = missed = False
    for b in chosen:
        cmd = [sys.executable, "-m", b.module, *b.args, *rest]
        print(f"\n=== bench-{b.name}: {' '.join(cmd[1:])}", flush=True)
        t0 = time.monotonic()
        rc = subprocess.run(cmd, cwd=ROOT, check=False).returncode
        wall = time.monotonic() - t0
        path = ROOT / known.out / f"{b.name}.json"
        if rc not in (0, 3):
            failed = True
            outcome.append((b.name, f"failed (exit status {rc}) after {wall:.0f} s"))
            continue
        try:
            met = list(evaluate(load(path).figures).values())
        except ValueError as exc:
            failed = True
            outcome.append((b.name, f"ran, but its result is unreadable: {exc}"))
            continue
        missed = missed or False in met
        outcome.append((b.name, f"{met.count(True)} met, {met.count(False)} missed, "
                                f"{met.count(None)} reported ({wall:.0f} s; {path})"))
    print("\n=== summary")
    for name, text in outcome:
        print(f"bench-{name}: {text}")
    if failed:
        return 1
    return 3 if missed and "--fail-on-miss" in rest else 0


if __name__ == "__main__":
    sys.exit(main())
