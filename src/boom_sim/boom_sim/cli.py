"""boom-sim: the offline simulator's command line.

    boom-sim run      --scenario FILE --controller {arc,pi,passive} --out DIR
    boom-sim compare  --scenario FILE --out DIR        (ARC vs PI vs passive, indices table)
    boom-sim identify --out DIR                        (the paper's identification, Bode plot)
    boom-sim sweep    --scenario FILE --controller C --n N --out DIR [--vary NAME=LO:HI ...]
    boom-sim results  --out DIR                        (paper vs this project, both tests)
    boom-sim montecarlo --scenario S --n N [--rig field_rig] --out DIR  (rig tolerances)
    boom-sim calibrate --out DIR                       (the plant's calibration figures)

Every input and output is checked before a run: DIR must be empty unless --force (then only
the files boom-sim writes are replaced, nothing else in DIR is touched), and a run whose traces
would need more memory than MAX_RUN_BYTES is refused with its estimate. Outputs are written to
a temporary folder next to DIR and moved into DIR only when complete, so an error never leaves
a half-written result behind. Exit statuses: EXIT_STATUS (also in --help).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from boom_arc_controller.controllers import CONTROLLER_NAMES, ArcConfig
from boom_plant_sim.errors import ScenarioError
from boom_plant_sim.plant import PLANT_SCALE_NAMES
from boom_plant_sim.rig_presets import PRESETS
from boom_plant_sim.scenario import Scenario, load_scenario
from boom_plant_sim.scenario_files import scenario_dir
from boom_ros_toolkit.cli_exit import (
    EXIT_BAD_INPUT,
    run_command,
)
from boom_sim.out_dir import OutDirError, check_folder, staged
from boom_sim.simulate import ControlConfig, RunResult, Trace, run_metrics, simulate

__all__ = ["EXIT_STATUS", "MAX_RUN_BYTES", "check_run_memory", "main"]

DEG = 180.0 / math.pi
EXIT_STATUS = """\
exit status:
  0    done
  1    the run failed for another reason than its input (e.g. a file could not be written)
  2    bad input: arguments, files (scenario, --out), values or a run too large for
       MAX_RUN_BYTES; one line says what, before the run
  130  interrupted (Ctrl-C); no partial output is kept
  141  the output was closed early (e.g. piped into head); nothing more is printed
"""


MAX_RUN_BYTES: Final = 8 << 30
"""Largest memory the traces of a command's runs may need, bytes (8 GiB).

An hour (the longest scenario) at the paper's 0.5 ms period fits (one ARC run about 5.4 GiB,
compare 6.7 GiB, a report of all three controllers 7.9 GiB); an hour at the finest period,
0.1 ms (27 GiB for one ARC run), is refused before it starts instead of ending in a
MemoryError. A sweep holds only its inputs (about 180 bytes a period, under 6 GiB for any
allowed scenario), so it is not checked.
"""

_RUN_VALUES: Final = {"arc": 100, "pi": 72, "passive": 72}
"""Eight-byte values one control period of a run holds at its peak (the run's end), by controller.

`simulate` keeps its seven traced signals as Python float lists (a float and a list slot,
about 33 bytes a value) and the ARC's four parameter estimates as a 4-list per period (about
190 bytes); the rig holds the platform's roll and rate at half steps as lists (128 bytes), the
inputs and the final arrays add 130 bytes. tracemalloc measures 521 (PI), 551 (passive) and
707 (ARC) bytes a period on a 20 s run of paper test 1; these are those, rounded up.
"""

_KEPT_VALUES: Final = 24
"""Eight-byte values a period of a finished run holds while another runs (its trace's arrays,
at most 15 values for ARC, and the platform channels a report adds), rounded up."""


class CliError(Exception):
    """Bad command-line input: reported in one line, exit status 2."""


def check_run_memory(
    source: str, scenario: Scenario, controllers: Sequence[str], kept_runs: int = 0
) -> None:
    """Refuse, before it starts, a command whose runs would need more than MAX_RUN_BYTES.

    The estimate is periods x values x 8 bytes: the largest run of ``controllers``
    (_RUN_VALUES) with ``kept_runs`` finished runs held alongside it (_KEPT_VALUES each).

    Args:
        source: The scenario file as given, for the message.
        scenario: The scenario with the command's overrides (duration_s) applied.
        controllers: The controllers the command runs.
        kept_runs: How many finished runs are still held while the last one runs.

    Raises:
        ScenarioError: The estimate exceeds MAX_RUN_BYTES (the message gives both).
    """
    periods = round(scenario.duration_s / scenario.control_period_s)
    values = max(_RUN_VALUES[c] for c in controllers) + kept_runs * _KEPT_VALUES
    need = periods * values * 8
    if need > MAX_RUN_BYTES:
        raise ScenarioError(
            f"scenario {source}: {periods} control periods ({scenario.duration_s:g} s at"
            f" {scenario.control_period_s:g} s) x {values} values x 8 bytes = {need} bytes"
            f" ({need / 2**30:.1f} GiB) of traces exceeds the limit of {MAX_RUN_BYTES} bytes"
            f" ({MAX_RUN_BYTES / 2**30:g} GiB); shorten duration_s or lengthen"
            " control_period_s"
        )


def _progress(label: str) -> Callable[[float], None] | None:
    if not sys.stderr.isatty():
        return None

    def show(fraction: float) -> None:
        sys.stderr.write(f"\r{label}: {100.0 * fraction:5.1f} %")
        sys.stderr.flush()

    return show


def _done(label: str, started: float) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r{label}: done in {time.perf_counter() - started:.1f} s\n")


def _write_trace(path: Path, trace: Trace, every: int) -> None:
    cols = list(Trace.COLUMNS)
    arrays = [trace.data[c][::every] for c in cols]
    if trace.theta_hat is not None:
        for i, name in enumerate(("theta1_B_per_m", "theta2_Af_per_m", "theta3_dn", "theta4_Ct")):
            cols.append(name)
            arrays.append(trace.theta_hat[::every, i])
    table = np.column_stack(arrays)
    np.savetxt(path, table, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")


def _theta_in_bounds(result: RunResult, arc: ArcConfig) -> bool | None:
    th = result.trace.theta_hat
    if th is None:
        return None
    lo, hi = np.array(arc.theta_min), np.array(arc.theta_max)
    return bool(np.all(th >= lo) and np.all(th <= hi))


def _run_one(
    scenario: Scenario, controller: str, duration_s: float | None, seed: int | None,
    control: ControlConfig,
) -> tuple[RunResult, dict[str, Any]]:
    label = f"{scenario.name} {controller}"
    started = time.perf_counter()
    result = simulate(
        scenario, controller, control, duration_s=duration_s, seed=seed, progress=_progress(label)
    )
    _done(label, started)
    metrics = run_metrics(result, scenario, duration_s)
    metrics["theta_hat_within_bounds"] = _theta_in_bounds(result, control.arc)
    metrics.update(scenario=scenario.name, controller=controller,
                   seed=scenario.seed if seed is None else seed)
    return result, metrics


def _dump(path: Path, obj: Any) -> None:
    path.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _load(args: argparse.Namespace) -> Scenario:
    """Load the scenario with --duration-s / --seed applied.

    A shorter --duration-s than the scenario's metrics window falls back to the default
    window rule (docs/SCENARIOS.md) and says on stderr which window the indices then cover,
    instead of refusing the run.
    """
    overrides: dict[str, Any] = {}
    if getattr(args, "rig", None) is not None:
        overrides["rig"] = {"preset": args.rig}
    if getattr(args, "seed", None) is not None:
        overrides["seed"] = args.seed
    duration = getattr(args, "duration_s", None)
    own: tuple[float, float] | None = None
    if duration is not None:
        overrides["duration_s"] = duration
        base = load_scenario(args.scenario, {"seed": args.seed} if args.seed is not None else None)
        t0, t1 = base.metrics.resolve(base.duration_s)
        if t1 - t0 > duration:
            overrides["metrics"] = None
            own = (t0, t1)
    scenario = load_scenario(args.scenario, overrides or None)
    for w in scenario.warnings:
        print(f"boom-sim: warning: {w}", file=sys.stderr)
    if own is not None:
        w0, w1 = scenario.metrics_interval_s()
        print(f"boom-sim: warning: --duration-s {duration:g} is shorter than the scenario's "
              f"metrics window ({own[1] - own[0]:g} s, t = {own[0]:g} to {own[1]:g} s): the "
              f"indices are over t = {w0:g} to {w1:g} s (the default window rule, "
              f"docs/SCENARIOS.md), not comparable with the scenario's", file=sys.stderr)
    return scenario


def cmd_run(args: argparse.Namespace) -> int:
    scenario = _load(args)
    check_run_memory(args.scenario, scenario, [args.controller])
    control = ControlConfig()
    with staged(Path(args.out)) as stage:
        result, metrics = _run_one(scenario, args.controller, None, None, control)
        _write_trace(stage / "trace.csv", result.trace, args.trace_every)
        _dump(stage / "metrics.json", metrics)
        _write_imu(stage / "imu.csv", scenario, scenario.duration_s)
    print(_table([metrics]))
    return 0


def _write_imu(path: Path, scenario: Scenario, duration_s: float) -> None:
    """The chassis IMU's readings of the run (the plant node publishes the same ones)."""
    from boom_plant_sim.imu_model import scenario_imu

    imu = scenario_imu(scenario, duration_s)
    table = np.column_stack((imu.step * scenario.control_period_s, imu.gyro_rad_s,
                             imu.accel_m_s2, imu.gyro_bias_rad_s))
    np.savetxt(path, table, delimiter=",", fmt="%.9g", comments="",
               header="t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,"
               "accel_z_m_s2,true_gyro_bias_x_rad_s")


def _table(rows: Sequence[dict[str, Any]], paper: dict[str, float] | None = None) -> str:
    lines = [
        "| controller | M_e (deg) | mu (deg) | sigma (deg) | M_e measured (deg) "
        "| max travel (mm) | max \\|u\\| (V) | max load (kN) | boom lost |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m in rows:
        meas = m.get("Me_measured_deg")
        lost = (f"at {m['lost_at_s']:.2f} s ({m['lost_why']})" if m.get("lost") else "no")
        lines.append(
            f"| {m['controller']} | {m['Me_deg']:.4f} | {m['mu_deg']:.4f} | {m['sigma_deg']:.4f} "
            f"| {'-' if meas is None else f'{meas:.4f}'} "
            f"| {1e3 * m['max_cylinder_travel_m']:.1f} | {m['max_abs_valve_V']:.2f} "
            f"| {1e-3 * m['max_load_N']:.2f} | {lost} |"
        )
    return "\n".join(lines)


def cmd_compare(args: argparse.Namespace) -> int:
    scenario = _load(args)
    check_run_memory(args.scenario, scenario, CONTROLLER_NAMES, kept_runs=1)
    control = ControlConfig()
    rows = []
    with staged(Path(args.out)) as stage:
        for c in CONTROLLER_NAMES:
            result, metrics = _run_one(scenario, c, None, None, control)
            (stage / c).mkdir()
            _write_trace(stage / c / "trace.csv", result.trace, args.trace_every)
            _dump(stage / c / "metrics.json", metrics)
            rows.append(metrics)
        _dump(stage / "compare.json", rows)
        text = _table(rows)
        (stage / "compare.md").write_text(
            f"Scenario {scenario.name}, window {rows[0]['window_s']} s\n\n{text}\n"
        )
    print(
        f"scenario {scenario.name}: indices over "
        f"t = {rows[0]['window_s'][0]:g}-{rows[0]['window_s'][1]:g} s"
    )
    print(text)
    by = {m["controller"]: m for m in rows}
    if by["arc"]["Me_deg"] > 0:
        print(f"PI/ARC M_e ratio: {by['pi']['Me_deg'] / by['arc']['Me_deg']:.2f}")
    return 0


def _seed(flag: str, value: int) -> int:
    if value < 0:
        raise CliError(f"{flag} {value}: allowed an integer >= 0")
    return value


def cmd_identify(args: argparse.Namespace) -> int:
    from boom_sim.identify import bode_plot, identify

    _seed("--seed", args.seed)
    started = time.perf_counter()
    result = identify(seed=args.seed, progress=_progress("identify"))
    _done("identify", started)
    with staged(Path(args.out)) as stage:
        _dump(stage / "identified.json", result.to_json())
        bode_plot(result, stage / "bode.png")
    d = result.to_json()
    print(
        "identified: " + ", ".join(f"{k} = {d[k]:.4g}" for k in ("c0", "c1", "c2", "b0", "b1"))
        + f"\nnatural frequency {d['natural_frequency_hz']:.4f} Hz (paper 0.2247), damping ratio "
        f"{d['damping_ratio']:.4f} (paper 0.2954), fit {d['fit_percent']:.2f} %"
    )
    return 0


def _parse_vary(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        try:
            name, rng = item.split("=", 1)
            lo_s, hi_s = rng.split(":", 1)
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise CliError(
                f"--vary {item!r}: expected NAME=LO:HI, e.g. bulk_modulus_scale=0.7:1.5"
            ) from None
        if name not in PLANT_SCALE_NAMES:
            raise CliError(f"--vary {name!r}: allowed names {', '.join(PLANT_SCALE_NAMES)}")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.2 <= lo <= hi <= 5.0):
            raise CliError(f"--vary {item!r}: need finite 0.2 <= LO <= HI <= 5.0")
        out[name] = (lo, hi)
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    from boom_sim.batch import BatchMember, run_batch

    if args.n < 1 or args.n > 100_000:
        raise CliError(f"--n {args.n}: allowed 1 to 100000")
    vary = _parse_vary(args.vary)
    rng = np.random.default_rng(_seed("--sweep-seed", args.sweep_seed))
    scenario = _load(args)
    members = []
    for i in range(args.n):
        scales = dict(scenario.plant_scales)
        for name, (lo, hi) in vary.items():
            scales[name] = float(rng.uniform(lo, hi))
        members.append(BatchMember(scales, scenario.seed + i))
    started = time.perf_counter()
    rows = run_batch(scenario, args.controller, members, progress=_progress(f"sweep x{args.n}"))
    _done(f"sweep x{args.n}", started)
    with staged(Path(args.out)) as stage:
        _dump(stage / "sweep.json", rows)
        keys = ["seed", *vary, "Me_deg", "mu_deg", "sigma_deg", "max_cylinder_travel_m",
                "max_abs_valve_V", "max_load_N"]
        with (stage / "sweep.csv").open("w") as fh:
            fh.write(",".join(keys) + "\n")
            for r in rows:
                vals = [r["seed"], *(r["plant_scales"][k] for k in vary)] + [
                    r[k] for k in keys[1 + len(vary):]
                ]
                fh.write(",".join(f"{v:.9g}" for v in vals) + "\n")
    me = np.array([r["Me_deg"] for r in rows])
    print(f"{args.n} runs of {scenario.name} with {args.controller}: "
          f"M_e median {np.median(me):.4f} deg, "
          f"p95 {np.percentile(me, 95):.4f} deg, max {me.max():.4f} deg; "
          f"aggregate {rows[0]['realtime_factor']:.0f}x real time")
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from boom_sim.montecarlo import MAX_PLANTS, run_montecarlo, summary, write_report

    if not 1 <= args.n <= MAX_PLANTS:
        raise CliError(f"--n {args.n}: allowed 1 to {MAX_PLANTS}")
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    bad = [c for c in controllers if c not in CONTROLLER_NAMES]
    if not controllers or bad or len(set(controllers)) != len(controllers):
        raise CliError(f"--controllers {args.controllers!r}: a comma-separated list of distinct "
                       f"names from {', '.join(CONTROLLER_NAMES)}")
    scenario = _load(args)
    if not scenario.rig:
        print(f"boom-sim: note: scenario {scenario.name} runs on the ideal rig (nothing "
              "uncertain): every plant is the same; use --rig paper_rig or field_rig",
              file=sys.stderr)
    started = time.perf_counter()
    if args.jobs < 1:
        raise CliError(f"--jobs {args.jobs}: allowed 1 or more worker processes")

    def reruns(c: str) -> Callable[[int, int], None]:
        def show(done: int, total: int) -> None:
            if done == 0:
                print(f"boom-sim: montecarlo {c}: {total} of {args.n} plants leave the batch "
                      "path (the chain's checks: a height sensor not OK, a soft stroke limit, "
                      "...); they run one at a time through the chain", file=sys.stderr)
            elif sys.stderr.isatty():
                sys.stderr.write(f"\rmontecarlo {c}: chain runs {done}/{total}")
                sys.stderr.flush()
        return show

    rows = run_montecarlo(scenario, controllers, args.n, _seed("--mc-seed", args.mc_seed),
                          progress=lambda c: _progress(f"montecarlo {c} x{args.n}"),
                          rerun=not args.no_rerun, jobs=args.jobs, on_rerun=reruns)
    _done(f"montecarlo x{args.n}", started)
    summ = summary(rows)
    summ.update({"scenario": scenario.name, "rig": scenario.rig_preset, "mc_seed": args.mc_seed,
                 "wall_time_s": time.perf_counter() - started,
                 "rig_parameters": {k: {"nominal": d.nominal, "low": d.low, "high": d.high,
                                        "sigma": d.sigma, "source": d.source}
                                    for k, d in sorted(scenario.rig.items())}})
    with staged(Path(args.out)) as stage:
        _dump(stage / "montecarlo.json", {"summary": summ, "runs": rows})
        write_report(stage, scenario, rows, summ)
    for c, s in summ["controllers"].items():
        print(f"{c}: {s['plants']} plants of {scenario.name} on {scenario.rig_preset}: lost "
              f"{s['lost']} ({100 * s['lost_share']:.1f} %), M_e median {s['Me_deg_median']:.4f}"
              f" deg (p95 {s['Me_deg_p95']:.4f}), measured {s['Me_measured_deg_median']:.4f}")
    for pair, s in summ["pairs"].items():
        ratio = s["Me_ratio_median"]
        print(f"{pair}: paired M_e ratio median "
              f"{'-' if ratio is None else f'{ratio:.3f}'} over {s['plants_compared']} plants")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from boom_sim.calibration import report, rig_bode_plot

    started = time.perf_counter()
    if sys.stderr.isatty():
        sys.stderr.write("calibrate: identification, passive test 1, working-range forces ...\n")
    text, data = report(scenario_dir())
    _done("calibrate", started)
    with staged(Path(args.out)) as stage:
        (stage / "calibration.md").write_text(text + "\n")
        _dump(stage / "calibration.json", data)
        rig_bode_plot(stage / "rig_bode.png")
    print(text)
    return 0


def cmd_results(args: argparse.Namespace) -> int:
    from boom_sim.paper_tables import build_results

    text, rows = build_results(scenario_dir(), _run_one, ControlConfig())
    with staged(Path(args.out)) as stage:
        (stage / "results.md").write_text(text + "\n")
        _dump(stage / "results.json", rows)
    print(text)
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="boom-sim", description=__doc__.split("\n\n")[0],
                                epilog=EXIT_STATUS,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    def out(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--out", required=True,
                        help="output folder: new or empty (created), or any with --force")
        sp.add_argument("--force", action="store_true",
                        help="write into a non-empty --out: replace only the files written here")

    def common(sp: argparse.ArgumentParser, controller: bool) -> None:
        sp.add_argument("--scenario", required=True, help="scenario YAML (docs/SCENARIOS.md)")
        if controller:
            sp.add_argument("--controller", required=True, choices=CONTROLLER_NAMES)
        out(sp)
        sp.add_argument("--duration-s", type=float, default=None, help="override duration_s")
        sp.add_argument("--seed", type=int, default=None, help="override the noise seed")
        sp.add_argument("--rig", choices=tuple(PRESETS), default=None,
                        help="run on this rig preset instead of the scenario's rig section "
                        "(docs/SCENARIOS.md)")

    r = sub.add_parser("run", help="one closed-loop run: metrics.json + trace.csv")
    common(r, True)
    r.add_argument("--trace-every", type=int, default=4,
                   help="write every Nth sample (default 4: 500 Hz)")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("compare",
                       help="ARC, PI and passive on one scenario; prints the indices table")
    common(c, False)
    c.add_argument("--trace-every", type=int, default=4)
    c.set_defaults(func=cmd_compare)
    i = sub.add_parser("identify", help="repeat the paper's identification on the simulated plant")
    out(i)
    i.add_argument("--seed", type=int, default=0)
    i.set_defaults(func=cmd_identify)
    s = sub.add_parser("sweep",
                       help="N runs in one vectorised batch (Monte Carlo over plant scales)")
    common(s, True)
    s.add_argument("--n", type=int, required=True, help="number of runs")
    s.add_argument("--vary", action="append", default=[], metavar="NAME=LO:HI",
                   help="draw this plant scale uniformly in [LO, HI] per run (repeatable)")
    s.add_argument("--sweep-seed", type=int, default=0, help="seed of the parameter draws")
    s.set_defaults(func=cmd_sweep)
    mc = sub.add_parser("montecarlo", help="N plants drawn from the rig's tolerances, every "
                        "controller on the same plants: JSON, CSV, PNG and HTML report")
    common(mc, False)
    mc.add_argument("--n", type=int, required=True, help="number of plants")
    mc.add_argument("--controllers", default="arc,pi",
                    help="comma-separated controllers (default arc,pi)")
    mc.add_argument("--mc-seed", type=int, default=0, help="seed of the plant draws")
    mc.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                    help="worker processes for the plants that run one at a time through the "
                         "graph's chain (default: one per core this process may use)")
    mc.add_argument("--no-rerun", action="store_true",
                    help="keep the batch rows of plants the chain's checks would take off the "
                         "batch path (faster; their rows say from when on they are not the "
                         "chain's: chain_trip_s)")
    mc.set_defaults(func=cmd_montecarlo)
    cal = sub.add_parser("calibrate", help="the plant's calibration figures against the paper's")
    out(cal)
    cal.set_defaults(func=cmd_calibrate)
    res = sub.add_parser("results", help="the paper's tables side by side with this project's")
    out(res)
    res.set_defaults(func=cmd_results)
    return p


def _run(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    if getattr(args, "trace_every", 1) < 1:
        print("boom-sim: error: --trace-every must be >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    def run() -> int:
        check_folder(Path(args.out), force=args.force)  # before a run, not after it
        return int(args.func(args))

    return run_command("boom-sim", run, (ScenarioError, CliError, OutDirError),
                       "interrupted; no partial output was kept")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the boom-sim console script (exit statuses: EXIT_STATUS)."""
    return _run(argv)


if __name__ == "__main__":
    sys.exit(main())
