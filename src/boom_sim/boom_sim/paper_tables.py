"""The paper's test conditions side by side with this project's figures (README table)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from boom_arc_controller.controllers import CONTROLLER_NAMES
from boom_plant_sim.scenario import load_scenario
from boom_sim.simulate import ControlConfig

__all__ = ["PAPER_FIGURES", "build_results"]

PAPER_FIGURES: dict[tuple[str, str], str] = {
    ("paper_tc1", "arc"): "M_e 0.176",
    ("paper_tc1", "pi"): "M_e ≈ 0.488",
    ("paper_tc1", "passive"): "amplitude 3.21",
    ("paper_tc2", "arc"): "slightly above test 1",
    ("paper_tc2", "pi"): "all above test 1",
    ("paper_tc2", "passive"): "—",
}


def build_results(
    config_dir: Path, run_one: Callable[..., tuple[Any, dict[str, Any]]], control: ControlConfig
) -> tuple[str, list[dict[str, Any]]]:
    """Run both paper scenarios with all three controllers; return (markdown, rows)."""
    rows: list[dict[str, Any]] = []
    for name in ("paper_tc1", "paper_tc2"):
        scenario = load_scenario(config_dir / f"{name}.yaml")
        for c in CONTROLLER_NAMES:
            _, m = run_one(scenario, c, None, None, control)
            m["plant_scales"] = dict(scenario.plant_scales)
            rows.append(m)
    by = {(r["scenario"], r["controller"]): r for r in rows}
    lines = [
        "| test | controller | paper (deg) | M_e (deg) | μ (deg) | σ (deg) "
        "| max \\|y − y_d\\| (mm) | max travel (mm) | max load (kN) | θ̂ in bounds |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        inb = r["theta_hat_within_bounds"]
        lines.append(
            f"| {r['scenario']} | {r['controller']} "
            f"| {PAPER_FIGURES[(r['scenario'], r['controller'])]} "
            f"| {r['Me_deg']:.4f} | {r['mu_deg']:.4f} | {r['sigma_deg']:.4f} "
            f"| {1e3 * r['max_tracking_error_m']:.3f} | {1e3 * r['max_cylinder_travel_m']:.1f} "
            f"| {1e-3 * r['max_load_N']:.2f} "
            f"| {'—' if inb is None else ('yes' if inb else 'NO')} |"
        )
    ratios = []
    for name in ("paper_tc1", "paper_tc2"):
        arc, pi = by[(name, "arc")], by[(name, "pi")]
        ratios.append(f"{name}: PI/ARC M_e = {pi['Me_deg'] / arc['Me_deg']:.2f}")
    scales = ", ".join(f"{k} {v:g}" for k, v in rows[0]["plant_scales"].items())
    text = "\n".join(lines) + "\n\n" + "; ".join(ratios) + (
        f"\n\nTruth / nominal plant scales in both scenarios: {scales}."
    )
    return text, rows
