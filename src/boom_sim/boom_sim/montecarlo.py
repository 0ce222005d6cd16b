"""Monte Carlo over a rig's tolerances: N seeded plants, each controller on the same plants.

The plants are drawn from the scenario's rig (``rig_presets.draw_rig``: one generator, seeded)
and run on the vectorised batch path (`boom_sim.batch.run_batch`), every controller on the same
N plants with the same noise seeds, so their results pair up plant by plant. A lost run (tip
strike, end stop, long saturation, non-finite) is a result: it is counted as lost and its
M_e is kept beside the verdict, never averaged into a median of the kept ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from boom_plant_sim.rig_presets import draw_rig
from boom_plant_sim.scenario import Scenario
from boom_sim.batch import BatchMember, RerunFn, run_batch
from boom_sim.simulate import ControlConfig, ProgressFn

__all__ = ["MAX_PLANTS", "run_montecarlo", "summary", "write_report"]

MAX_PLANTS = 100_000


def run_montecarlo(scenario: Scenario, controllers: Sequence[str], n: int, seed: int,
                   control: ControlConfig | None = None,
                   progress: Callable[[str], ProgressFn | None] | None = None,
                   rerun: bool = True, jobs: int = 1,
                   on_rerun: Callable[[str], RerunFn | None] | None = None,
                   ) -> dict[str, list[dict[str, Any]]]:
    """Per controller, the metrics of the N drawn plants (batch rows, with ``rig`` values).

    ``rerun``, ``jobs``: as `run_batch` (a plant the graph's chain would take off the batch
    path runs again on its own); ``on_rerun(controller)``: its progress callback.
    """
    if not 1 <= n <= MAX_PLANTS:
        raise ValueError(f"--n {n}: allowed 1 to {MAX_PLANTS}")
    draws = draw_rig(scenario.rig, n, seed)
    members = [BatchMember(dict(scenario.plant_scales), scenario.seed + i, rig)
               for i, rig in enumerate(draws)]
    out = {}
    for c in controllers:
        out[c] = run_batch(scenario, c, members, control,
                           progress=None if progress is None else progress(c), rerun=rerun,
                           jobs=jobs, on_rerun=None if on_rerun is None else on_rerun(c))
    return out


def summary(rows: Mapping[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Summarise the runs: per controller and per pair of controllers.

    Per controller: the lost share and why, M_e median and p95 (true and measured roll, over
    all plants, lost ones included), how many plants ran on their own through the graph's
    chain (``chain_runs``) and how many batch rows are not the chain's past a trip of its
    checks (``batch_rows_past_a_trip``, 0 unless run without reruns); per pair, the median
    of the paired M_e ratio.
    """
    out: dict[str, Any] = {"controllers": {}, "pairs": {}}

    def ranked(values: list[float]) -> np.ndarray:
        # a diverged run (NaN or inf M_e) ranks above every number: +inf; the statistics
        # take order statistics ("nearest"), which an inf does not turn into NaN
        a = np.asarray(values, dtype=float)
        return np.where(np.isfinite(a), a, np.inf)

    def stat(a: np.ndarray, q: float) -> float:
        return float(np.percentile(a, q, method="nearest"))

    for c, rs in rows.items():
        me = ranked([r["Me_deg"] for r in rs])
        mm = ranked([r["Me_measured_deg"] for r in rs])
        lost = np.array([r["lost"] for r in rs])
        reasons: dict[str, int] = {}
        for r in rs:
            if r["lost"]:
                reasons[r["lost_why"]] = reasons.get(r["lost_why"], 0) + 1
        out["controllers"][c] = {
            "plants": len(rs), "lost": int(lost.sum()), "lost_share": float(lost.mean()),
            "lost_why": reasons,
            "Me_deg_median": stat(me, 50), "Me_deg_p95": stat(me, 95),
            "Me_measured_deg_median": stat(mm, 50), "Me_measured_deg_p95": stat(mm, 95),
            "Me_deg_median_of_kept": stat(me[~lost], 50) if (~lost).any() else None,
            "chain_runs": sum(bool(r.get("single_run")) for r in rs),
            "batch_rows_past_a_trip": sum(
                1 for r in rs if not r.get("single_run") and r.get("chain_trip_s") is not None
                and (r["lost_at_s"] is None or r["chain_trip_s"] < r["lost_at_s"])),
        }
    names = list(rows)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ra = ranked([r["Me_deg"] for r in rows[a]])
            rb = ranked([r["Me_deg"] for r in rows[b]])
            both = np.isfinite(ra) & np.isfinite(rb) & (ra > 0)
            out["pairs"][f"{b}/{a}"] = {
                "Me_ratio_median": stat(rb[both] / ra[both], 50) if both.any() else None,
                "plants_compared": int(both.sum()),
                f"share_{a}_better": float(np.mean(ra < rb)),
            }
    return out


_SCATTER = ("flow_gain_scale", "bending_frequency_hz", "valve_dead_band_v", "valve_null_bias_v")


def write_report(stage: Path, scenario: Scenario, rows: Mapping[str, list[dict[str, Any]]],
                 summ: Mapping[str, Any]) -> None:
    """montecarlo.csv, report.png and report.html into ``stage``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows)
    params = sorted(next(iter(rows.values()))[0]["rig"])
    with (stage / "montecarlo.csv").open("w") as fh:
        fh.write(",".join(["controller", "plant", "seed", *params, "Me_deg", "Me_measured_deg",
                           "mu_deg", "sigma_deg", "lost", "lost_at_s", "lost_why"]) + "\n")
        for c, rs in rows.items():
            for i, r in enumerate(rs):
                vals = [c, str(i), str(r["seed"]), *(f"{r['rig'][k]:.9g}" for k in params),
                        *(f"{r[k]:.9g}" for k in ("Me_deg", "Me_measured_deg", "mu_deg",
                                                  "sigma_deg")),
                        str(int(r["lost"])),
                        "" if r["lost_at_s"] is None else f"{r['lost_at_s']:.6g}",
                        r["lost_why"] or ""]
                fh.write(",".join(vals) + "\n")
    scatter = [p for p in _SCATTER if p in params]
    fig, axes = plt.subplots(2, 2 + math.ceil(len(scatter) / 2), figsize=(15, 8))
    ax = axes[0][0]
    me = [[r["Me_deg"] for r in rows[c]] for c in names]
    mm = [[r["Me_measured_deg"] for r in rows[c]] for c in names]
    pos = np.arange(len(names))
    ax.boxplot(me, positions=pos - 0.18, widths=0.3, showfliers=True)
    ax.boxplot(mm, positions=pos + 0.18, widths=0.3, showfliers=True,
               boxprops={"color": "C1"}, medianprops={"color": "C1"})
    ax.set_xticks(pos, names)
    ax.set_yscale("log")
    ax.set_ylabel("M_e (deg): true roll (black), measured roll (orange)")
    ax.set_title(f"{scenario.name} on {scenario.rig_preset}: {len(me[0])} plants")
    ax = axes[1][0]
    shares = [summ["controllers"][c]["lost_share"] * 100 for c in names]
    ax.bar(names, shares, color="C3")
    ax.set_ylabel("boom lost (% of plants)")
    ax.set_ylim(0, 100)
    for x, v in zip(names, shares, strict=True):
        ax.text(x, v + 2, f"{v:.0f} %", ha="center")
    ax = axes[0][1]
    if len(names) >= 2:
        a, b = names[0], names[1]
        ra = np.array([r["Me_deg"] for r in rows[a]])
        rb = np.array([r["Me_deg"] for r in rows[b]])
        ax.hist(np.log10(rb / ra), bins=40, color="C2")
        ax.axvline(0.0, color="k")
        ax.set_xlabel(f"log10(M_e {b} / M_e {a}) per plant (> 0: {a} better)")
        ax.set_title("paired difference")
    else:
        ax.axis("off")
    flat = [ax for row in axes for ax in row[1:]][1:]
    for ax, param in zip(flat, scatter, strict=False):
        for j, c in enumerate(names):
            xs = [r["rig"][param] for r in rows[c]]
            ys = [r["Me_deg"] for r in rows[c]]
            lost = [r["lost"] for r in rows[c]]
            ax.scatter(xs, ys, s=6, color=f"C{j}", label=c, alpha=0.6)
            ax.scatter([v for v, g in zip(xs, lost, strict=True) if g],
                       [v for v, g in zip(ys, lost, strict=True) if g], s=14, marker="x",
                       color=f"C{j}")
        ax.set_yscale("log")
        ax.set_xlabel(param)
        ax.set_ylabel("M_e (deg); x: lost")
        ax.legend(fontsize=8)
    for ax in flat[len(scatter):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(stage / "report.png", dpi=100)
    plt.close(fig)
    lines = ["<!doctype html><html><head><meta charset='utf-8'><title>Monte Carlo: "
             f"{scenario.name} on {scenario.rig_preset}</title></head><body>",
             f"<h1>{scenario.name} on {scenario.rig_preset}</h1>",
             "<table border='1' cellpadding='4'><tr><th>controller</th><th>plants</th>"
             "<th>lost</th><th>M_e median (deg)</th><th>M_e p95</th>"
             "<th>measured M_e median</th><th>why lost</th></tr>"]
    for c, s in summ["controllers"].items():
        lines.append(f"<tr><td>{c}</td><td>{s['plants']}</td><td>{s['lost']} "
                     f"({100 * s['lost_share']:.1f} %)</td><td>{s['Me_deg_median']:.4f}</td>"
                     f"<td>{s['Me_deg_p95']:.4f}</td><td>{s['Me_measured_deg_median']:.4f}"
                     f"</td><td>{s['lost_why'] or '-'}</td></tr>")
    lines += ["</table>", "<p><img src='report.png' alt='Monte Carlo report'></p>",
              "<p>Rig parameters drawn: " + ", ".join(params) + " (montecarlo.csv has every "
              "plant).</p></body></html>"]
    (stage / "report.html").write_text("\n".join(lines) + "\n")
