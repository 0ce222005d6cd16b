"""Speed benchmarks of the offline simulator (issue 2 §6). Not a test: numbers to report.

    .venv/bin/python tools/bench.py [--repeats 3] [--batch-n 1000]

1. One closed-loop run at the 0.5 ms control period (paper_tc1, each controller, 20 s
   simulated): median real-time factor over the repeats. Target >= 10x.
2. The vectorised batch: N runs of paper_tc1 with ARC, 2 s simulated each, per-run plant
   scales and seeds: median aggregate real-time factor (N x simulated / wall). Target >= 500x
   at N = 1000. Both measured side by side in one process.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from boom_plant_sim.scenario import load_scenario
from boom_sim.batch import BatchMember, run_batch
from boom_sim.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batch-n", type=int, default=1000)
    args = ap.parse_args()
    tc1 = ROOT / "scenarios" / "paper_tc1.yaml"
    single = load_scenario(tc1, {"duration_s": 20.0, "metrics": {"window_s": 10.0}})
    for controller in ("arc", "pi", "passive"):
        rtf = []
        for _ in range(args.repeats):
            r = simulate(single, controller)
            rtf.append(single.duration_s / r.wall_time_s)
        print(f"single run {controller:7s}: median {statistics.median(rtf):6.1f}x real time "
              f"(runs: {', '.join(f'{x:.1f}' for x in rtf)})", flush=True)
    short = load_scenario(tc1, {"duration_s": 2.0, "metrics": {"window_s": 1.0}})
    members = [
        BatchMember({**short.plant_scales, "bulk_modulus_scale": 0.8 + 0.6 * i / args.batch_n}, i)
        for i in range(args.batch_n)
    ]
    agg = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        rows = run_batch(short, "arc", members)
        wall = time.perf_counter() - t0
        agg.append(args.batch_n * short.duration_s / wall)
        del rows
    print(f"batch N={args.batch_n} arc: median aggregate {statistics.median(agg):6.0f}x real time "
          f"(runs: {', '.join(f'{x:.0f}' for x in agg)})")


if __name__ == "__main__":
    main()
