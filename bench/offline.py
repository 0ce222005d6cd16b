"""Speed of the offline simulator: one closed-loop run against the vectorised batch.

    .venv/bin/python -m bench.offline [--repeats 3] [--batch-n 1000] [--quick]

1. One closed-loop run at the 0.5 ms control period through the graph's chain (paper_tc1, each
   controller, 20 s simulated): real-time factor (simulated over wall time) per repeat;
   reported.
2. The vectorised batch: N runs of paper_tc1 with the ARC, 2 s simulated each, per-run plant
   scales and seeds: aggregate real-time factor (N x simulated / wall) per repeat. Target
   >= 500x at N = 1000 (1000 plants x 60 s in 2 minutes).
3. The same batch on the field rig, every effect of the real rig on (bending mode, valve dead
   band, hysteresis and null bias, ultrasonic sensors over a canopy, every tolerance drawn:
   ``boom-sim montecarlo``'s plants): aggregate real-time factor; the same target.

Each batch runs in one process and in ``--jobs`` forked processes (default: one per core, as
``boom-sim montecarlo`` runs it), the batch path alone (no single runs of the members the
graph's chain would take off it: their share is reported, ``field_rig_leave_share``).
Everything is measured side by side: every repeat runs the three single runs and then the
batches, so the ratios are per repeat (``batch_over_single``, ``jobs_over_one``).
``--quick``: one repeat of 2 s single runs and a batch of 20.
"""

from __future__ import annotations

import os
import sys
import time

from bench import stats
from bench.machine import ROOT
from bench.result import Record, parse, parser
from boom_plant_sim.rig_presets import draw_rig
from boom_plant_sim.scenario import load_scenario
from boom_sim.batch import BatchMember, run_batch
from boom_sim.simulate import simulate

CONTROLLERS = ("arc", "pi", "passive")


def main(argv: list[str] | None = None) -> int:
    """Command line: see the module docstring."""
    ap = parser("bench.offline", __doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batch-n", type=int, default=1000)
    ap.add_argument("--single-s", type=float, default=20.0,
                    help="simulated time of a single run, s (default 20)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="processes of the parallel batch (default: one per core)")
    args, argv = parse(ap, argv, {"repeats": 1, "batch_n": 20, "single_s": 2.0})
    if args.repeats < 1 or args.batch_n < 1 or not args.single_s > 0:
        ap.error("--repeats and --batch-n must be >= 1, --single-s > 0")
    rec = Record("offline", "bench.offline", argv, args)
    tc1 = ROOT / "scenarios" / "paper_tc1.yaml"
    single = load_scenario(tc1, {"duration_s": args.single_s,
                                 "metrics": {"window_s": args.single_s / 2}})
    short = load_scenario(tc1, {"duration_s": 2.0, "metrics": {"window_s": 1.0}})
    members = [
        BatchMember({**short.plant_scales, "bulk_modulus_scale": 0.8 + 0.6 * i / args.batch_n}, i)
        for i in range(args.batch_n)
    ]
    field = load_scenario(tc1, {"duration_s": 2.0, "metrics": {"window_s": 1.0},
                                "rig": {"preset": "field_rig"}})
    field_members = [BatchMember(dict(field.plant_scales), i, rig)
                     for i, rig in enumerate(draw_rig(field.rig, args.batch_n, seed=0))]
    rtf: dict[str, list[float]] = {c: [] for c in CONTROLLERS}
    agg: dict[tuple[str, int], list[float]] = {}
    leave: list[float] = []
    for rep in range(args.repeats):
        for controller in CONTROLLERS:
            r = simulate(single, controller)
            rtf[controller].append(single.duration_s / r.wall_time_s)
        for rig, sc, mem in (("ideal", short, members), ("field", field, field_members)):
            for jobs in (1, args.jobs):
                t0 = time.perf_counter()
                rows = run_batch(sc, "arc", mem, rerun=False, jobs=jobs)
                agg.setdefault((rig, jobs), []).append(
                    args.batch_n * sc.duration_s / (time.perf_counter() - t0))
                if rig == "field" and jobs == 1:
                    leave.append(sum(
                        r["chain_trip_s"] is not None
                        and (r["lost_at_s"] is None or r["chain_trip_s"] < r["lost_at_s"])
                        for r in rows) / len(rows))
                del rows
        print(f"[{rep + 1}] single run " + ", ".join(f"{c} {rtf[c][-1]:.1f}x"
                                                     for c in CONTROLLERS)
              + f"; batch N={args.batch_n} arc {agg['ideal', 1][-1]:.0f}x real time "
              f"({agg['ideal', args.jobs][-1]:.0f}x on {args.jobs} processes), on the field "
              f"rig {agg['field', 1][-1]:.0f}x ({agg['field', args.jobs][-1]:.0f}x); "
              f"{100 * leave[-1]:.0f} % of the field-rig plants leave the batch path",
              flush=True)
    for c in CONTROLLERS:
        rec.add(f"single_rtf_{c}", f"single run, {c}, {args.single_s:g} s simulated",
                "x real time", rtf[c])
    rec.add("batch_rtf_arc", f"batch of {args.batch_n} runs, arc, 2 s each, one process: "
            "aggregate", "x real time", agg["ideal", 1])
    rec.add("batch_rtf_arc_jobs", f"the same batch on {args.jobs} processes", "x real time",
            agg["ideal", args.jobs])
    rec.add("batch_rtf_arc_field_rig", f"batch of {args.batch_n} field-rig plants (every "
            "tolerance drawn), arc, 2 s each, one process: aggregate", "x real time",
            agg["field", 1])
    rec.add("batch_rtf_arc_field_rig_jobs", f"the same field-rig batch on {args.jobs} "
            "processes", "x real time", agg["field", args.jobs])
    rec.add("field_rig_leave_share", "field-rig plants the chain's checks take off the batch "
            "path before their boom is lost (boom-sim montecarlo runs them one at a time)",
            "share", leave)
    rec.add("field_over_ideal_batch", "field-rig batch over the ideal-rig batch, per repeat",
            "x", stats.paired_ratios(agg["field", 1], agg["ideal", 1]))
    rec.add("jobs_over_one", f"{args.jobs} processes over one, ideal-rig batch, per repeat",
            "x", stats.paired_ratios(agg["ideal", args.jobs], agg["ideal", 1]))
    rec.add("batch_over_single", "batch aggregate (one process) over one arc run, per repeat",
            "x", stats.paired_ratios(agg["ideal", 1], rtf["arc"]))
    return rec.finish(args.out, args.fail_on_miss)


if __name__ == "__main__":
    sys.exit(main())
