"""Analysis report of one or more runs: indices table, figures like the paper's 10–13, HTML.

Figures (matplotlib, Agg backend, PNG at 120 dpi):

    roll_to_target.png   Fig. 10: roll to target of each active controller (deg)
    passive_roll.png     Fig. 11: roll to target without control, with the platform roll (deg)
    theta_hat.png        Fig. 12: the ARC's parameter estimates θ̂1..θ̂4
    tracking_error.png   Fig. 13: roll error of the active controllers (deg) and the cylinder's
                         servo error y − y_d (mm)
    report.png           the four panels in one figure (the README shows it)

plus ``indices.json`` / ``indices.csv`` (M_e, μ, σ of the roll to target over the window, in
degrees, and the largest |y − y_d| in the window) and ``report.html``: one self-contained page
(the PNGs inlined as data: URIs, no external file). The indices are those of
boom_model.metrics, the same code that boom-sim and the plant node use.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from boom_model.metrics import window_mask
from boom_tools.traces import BoomTrace, TraceError

__all__ = ["FIGURES", "ReportRow", "index_rows", "markdown_table", "write_report"]

DEG = 180.0 / math.pi
FIGURES = ("roll_to_target", "passive_roll", "theta_hat", "tracking_error")
COLORS = {"arc": "tab:blue", "pi": "tab:orange", "passive": "tab:gray"}
THETA_NAMES = ("θ̂1 = B/m [1/s]", "θ̂2 = A_f/m [m/s²]", "θ̂3 = d_n/m [m/s²]",
               "θ̂4 = C_t [m³/(s Pa)]")
"""The ARC's parameter vector as boom_arc_controller.controllers.ArcConfig documents it."""


@dataclass(frozen=True)
class ReportRow:
    """Indices of one run over its window (degrees, metres)."""

    label: str
    controller: str
    source: str
    window_s: tuple[float, float]
    Me_deg: float
    mu_deg: float
    sigma_deg: float
    max_tracking_error_m: float | None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN-free)."""
        return {"label": self.label, "controller": self.controller, "source": self.source,
                "window_s": list(self.window_s), "Me_deg": self.Me_deg, "mu_deg": self.mu_deg,
                "sigma_deg": self.sigma_deg, "max_tracking_error_m": self.max_tracking_error_m}


def index_rows(traces: Sequence[BoomTrace], window: str | float | None = None) -> list[ReportRow]:
    """The indices of every trace over its window (see BoomTrace.resolve_window)."""
    rows = []
    for tr in traces:
        w = tr.resolve_window(window)
        ix = tr.roll_indices(w).scaled(DEG)
        err = tr.tracking_error()
        max_err = None
        if err is not None:
            sel = window_mask(err.t_s, *w) & np.isfinite(err.values)
            max_err = float(np.max(np.abs(err.values[sel]))) if np.any(sel) else None
        rows.append(ReportRow(tr.label, tr.controller, tr.source, w, ix.max_abs, ix.mean_abs,
                              ix.std_abs, max_err))
    return rows


def _color(tr: BoomTrace, i: int) -> str:
    return COLORS.get(tr.controller, f"C{i % 10}")


def _passive(tr: BoomTrace) -> bool:
    return tr.controller == "passive"


def _shade(ax: Any, w: tuple[float, float]) -> None:
    ax.axvspan(w[0], w[1], color="0.92", zorder=0, lw=0)


def _panel_roll(ax: Any, traces: Sequence[BoomTrace], rows: Sequence[ReportRow]) -> bool:
    drawn = False
    for i, (tr, row) in enumerate(zip(traces, rows, strict=True)):
        if _passive(tr):
            continue
        ch = tr["roll_to_target_rad"]
        ax.plot(ch.t_s, DEG * ch.values, lw=0.8, color=_color(tr, i),
                label=f"{tr.label} (M_e {row.Me_deg:.3f}°)")
        drawn = True
    if drawn:
        _shade(ax, rows[0].window_s)
    ax.set(title="Fig. 10: roll to target", xlabel="t [s]", ylabel="roll to target [deg]")
    return drawn


def _panel_passive(ax: Any, traces: Sequence[BoomTrace], rows: Sequence[ReportRow]) -> bool:
    drawn = False
    for tr, row in zip(traces, rows, strict=True):
        if not _passive(tr):
            continue
        ch = tr["roll_to_target_rad"]
        ax.plot(ch.t_s, DEG * ch.values, lw=0.9, color=COLORS["passive"],
                label=f"{tr.label}: roll to target (M_e {row.Me_deg:.2f}°)")
        for name, label, ls in (("platform_roll_rad", "platform roll", "--"),
                                ("target_roll_rad", "target roll", ":")):
            if tr.has(name) and np.any(np.abs(tr[name].values) > 1e-9):
                p = tr[name]
                ax.plot(p.t_s, DEG * p.values, lw=0.8, ls=ls, color="k", label=label)
        _shade(ax, row.window_s)
        drawn = True
    ax.set(title="Fig. 11: passive suspension", xlabel="t [s]", ylabel="roll [deg]")
    return drawn


def _panel_theta(axes: Sequence[Any], traces: Sequence[BoomTrace]) -> bool:
    drawn = False
    for i, tr in enumerate(traces):
        if not tr.has("theta_hat"):
            continue
        ch = tr["theta_hat"]
        for j, ax in enumerate(axes):
            ax.plot(ch.t_s, ch.values[:, j], lw=0.9, color=_color(tr, i), label=tr.label)
        drawn = True
    for j, ax in enumerate(axes):
        ax.set(ylabel=THETA_NAMES[j], xlabel="t [s]")
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
    axes[0].set_title("Fig. 12: ARC parameter estimates")
    return drawn


def _panel_tracking(ax_roll: Any, ax_y: Any, traces: Sequence[BoomTrace]) -> bool:
    drawn = False
    for i, tr in enumerate(traces):
        if _passive(tr):
            continue
        ch = tr["roll_to_target_rad"]
        ax_roll.plot(ch.t_s, DEG * ch.values, lw=0.8, color=_color(tr, i), label=tr.label)
        err = tr.tracking_error()
        if err is not None:
            ax_y.plot(err.t_s, 1e3 * err.values, lw=0.8, color=_color(tr, i), label=tr.label)
        drawn = True
    ax_roll.set(title="Fig. 13: tracking errors", ylabel="roll error [deg]")
    ax_y.set(xlabel="t [s]", ylabel="y − y_d [mm]")
    return drawn


def _legend(*axes: Any) -> None:
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
        ax.grid(True, lw=0.3)


def _figures(traces: Sequence[BoomTrace], rows: Sequence[ReportRow], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[str] = []

    def save(fig: Any, name: str, drawn: bool) -> None:
        if drawn:
            fig.tight_layout()
            fig.savefig(out / f"{name}.png", dpi=120)
            written.append(name)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    drawn = _panel_roll(ax, traces, rows)
    _legend(ax)
    save(fig, "roll_to_target", drawn)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    drawn = _panel_passive(ax, traces, rows)
    _legend(ax)
    save(fig, "passive_roll", drawn)
    fig, axs = plt.subplots(4, 1, figsize=(8, 7), sharex=True)
    drawn = _panel_theta(list(axs), traces)
    _legend(*axs)
    save(fig, "theta_hat", drawn)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    drawn = _panel_tracking(a1, a2, traces)
    _legend(a1, a2)
    save(fig, "tracking_error", drawn)

    # all in one: roll | passive ; theta (4 stacked) | tracking (2 stacked)
    fig = plt.figure(figsize=(13, 9))
    grid = fig.add_gridspec(6, 2, height_ratios=(1.4, 1.4, 0.7, 0.7, 0.7, 0.7))
    ax_roll = fig.add_subplot(grid[0:2, 0])
    ax_pass = fig.add_subplot(grid[0:2, 1])
    ax_th = [fig.add_subplot(grid[2 + j, 0]) for j in range(4)]
    ax_tr = [fig.add_subplot(grid[2:4, 1]), fig.add_subplot(grid[4:6, 1])]
    _panel_roll(ax_roll, traces, rows)
    _panel_passive(ax_pass, traces, rows)
    _panel_theta(ax_th, traces)
    _panel_tracking(ax_tr[0], ax_tr[1], traces)
    _legend(ax_roll, ax_pass, *ax_th, *ax_tr)
    save(fig, "report", True)
    return written


def _csv(rows: Sequence[ReportRow]) -> str:
    lines = ["label,controller,window_start_s,window_end_s,Me_deg,mu_deg,sigma_deg,"
             "max_tracking_error_m,source"]
    for r in rows:
        err = "" if r.max_tracking_error_m is None else f"{r.max_tracking_error_m:.9g}"
        src = r.source.replace('"', "'")
        lines.append(f"{r.label},{r.controller},{r.window_s[0]:.9g},{r.window_s[1]:.9g},"
                     f"{r.Me_deg:.9g},{r.mu_deg:.9g},{r.sigma_deg:.9g},{err},\"{src}\"")
    return "\n".join(lines) + "\n"


def markdown_table(rows: Sequence[ReportRow]) -> str:
    """The indices as a Markdown table (printed by boom-report)."""
    lines = ["| run | controller | window (s) | M_e (deg) | μ (deg) | σ (deg) "
             "| max \\|y − y_d\\| (mm) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        err = "—" if r.max_tracking_error_m is None else f"{1e3 * r.max_tracking_error_m:.3f}"
        lines.append(f"| {r.label} | {r.controller or '?'} | {r.window_s[0]:g}–{r.window_s[1]:g} "
                     f"| {r.Me_deg:.4f} | {r.mu_deg:.4f} | {r.sigma_deg:.4f} | {err} |")
    return "\n".join(lines)


def _html(rows: Sequence[ReportRow], figures: Sequence[str], out: Path, title: str,
          notes: Sequence[str]) -> str:
    esc = html.escape
    head = ("<tr><th>run</th><th>controller</th><th>window (s)</th><th>M<sub>e</sub> (deg)</th>"
            "<th>μ (deg)</th><th>σ (deg)</th><th>max |y − y<sub>d</sub>| (mm)</th>"
            "<th>source</th></tr>")
    body = []
    for r in rows:
        err = "—" if r.max_tracking_error_m is None else f"{1e3 * r.max_tracking_error_m:.3f}"
        body.append(
            f"<tr><td>{esc(r.label)}</td><td>{esc(r.controller or '?')}</td>"
            f"<td>{r.window_s[0]:g}–{r.window_s[1]:g}</td><td>{r.Me_deg:.4f}</td>"
            f"<td>{r.mu_deg:.4f}</td><td>{r.sigma_deg:.4f}</td><td>{err}</td>"
            f"<td>{esc(r.source)}</td></tr>")
    imgs = []
    for name in ("report", *[f for f in FIGURES if f in figures]):
        data = base64.b64encode((out / f"{name}.png").read_bytes()).decode("ascii")
        imgs.append(f'<figure><img alt="{name}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{name}.png</figcaption></figure>")
    missing = [f for f in FIGURES if f not in figures]
    extra = [*notes]
    if missing:
        extra.append("Not drawn (no run with the data): " + ", ".join(missing) + ".")
    note_html = "".join(f"<p>{esc(n)}</p>" for n in extra)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1300px}}
table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}
img{{max-width:100%}}figure{{margin:1em 0}}</style></head><body>
<h1>{esc(title)}</h1>
<p>Indices of the roll to target (paper: M<sub>e</sub> = max |e|, μ = mean |e|,
σ = standard deviation of |e|) over the window, degrees.</p>
<table>{head}{''.join(body)}</table>{note_html}
{''.join(imgs)}
</body></html>
"""


def write_report(
    traces: Sequence[BoomTrace], out: Path, window: str | float | None = None,
    title: str = "Boom roll control report", notes: Sequence[str] = (),
) -> list[ReportRow]:
    """Write indices.json, indices.csv, the PNGs and report.html into ``out`` (must exist).

    Raises:
        TraceError: No trace, or a trace without roll samples in its window.
    """
    if not traces:
        raise TraceError("no runs to report on")
    rows = index_rows(traces, window)
    (out / "indices.json").write_text(
        json.dumps([r.to_json() for r in rows], indent=2, allow_nan=False) + "\n")
    (out / "indices.csv").write_text(_csv(rows))
    figures = _figures(traces, rows, out)
    (out / "report.html").write_text(_html(rows, figures, out, title, notes), encoding="utf-8")
    return rows
