"""The picture of the node graph, drawn from the node registry's topic table (no ROS).

    .venv/bin/python -m boom_bringup.graph_picture --out docs/node_graph.svg --force

One box per node of a simulated run (boom_bringup.registry.GRAPH), one lane per topic from the
node that publishes it to each that subscribes it, labelled with the topic. ``/clock`` (the
plant's simulated time, read by every node) is left out; its lanes would hide the rest.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from boom_bringup import registry
from boom_bringup.registry import NodeSpec

__all__ = ["draw", "edges", "lanes", "main"]

LEFT_OUT = frozenset({"/clock"})
"""Topics not drawn: every sim-time node reads the plant's clock."""


def edges(nodes: Sequence[NodeSpec]) -> list[tuple[str, str, str]]:
    """(publisher, subscriber, topic) for every topic two of ``nodes`` share, in node order."""
    out = []
    for pub in nodes:
        for topic in pub.publishes:
            if topic in LEFT_OUT:
                continue
            for sub in nodes:
                if sub is not pub and topic in sub.subscribes:
                    out.append((pub.name, sub.name, topic))
    return out


def lanes(nodes: Sequence[NodeSpec]) -> list[tuple[str, str, tuple[str, ...]]]:
    """(topics, publisher, subscribers) per lane: topics with the same ends share one."""
    by_ends: dict[tuple[str, tuple[str, ...]], list[str]] = {}
    grouped: dict[tuple[str, str], list[str]] = {}
    for pub, sub, topic in edges(nodes):
        grouped.setdefault((pub, topic), []).append(sub)
    for (pub, topic), subs in grouped.items():
        by_ends.setdefault((pub, tuple(subs)), []).append(topic)
    return [(", ".join(topics), pub, subs) for (pub, subs), topics in by_ends.items()]


def draw(nodes: Sequence[NodeSpec], path: Path) -> None:
    """Draw ``nodes`` into ``path``: boxes left to right, one lane per topic.

    A lane runs from its publisher to its subscribers: above the boxes when it flows to the
    right, below when it feeds back.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    plt.rcParams["svg.fonttype"] = "none"  # text stays text: small, searchable
    plt.rcParams["svg.hashsalt"] = "boom"  # the same ids every time: the same file
    order = [n.name for n in nodes]
    if "plant_sim" in order:  # the chain starts at the plant's sensors
        order.insert(0, order.pop(order.index("plant_sim")))
    spec = {n.name: n for n in nodes}
    x = {name: 2.7 * i for i, name in enumerate(order)}
    width, height = 2.0, 0.9
    rows = lanes([spec[n] for n in order])
    up = [r for r in rows if max(order.index(s) for s in r[2]) > order.index(r[1])]
    down = [r for r in rows if r not in up]
    fig, ax = plt.subplots(figsize=(2.45 * len(order) + 1.0, 1.6 + 0.42 * (len(rows) + 2)))
    ax.axis("off")
    for name in order:
        ax.add_patch(FancyBboxPatch((x[name] - width / 2, -height / 2), width, height,
                                    boxstyle="round,pad=0.04", fc="#e8f0fa", ec="#1f4e79",
                                    lw=1.4))
        ax.text(x[name], 0.12, name, ha="center", va="center", fontsize=10, fontweight="bold")
        ax.text(x[name], -0.2, spec[name].package, ha="center", va="center", fontsize=7.5,
                color="#444444")
    step = 0.42
    for sign, group, colour in ((1, up, "#1f4e79"), (-1, down, "#a33b20")):
        for i, (topics, pub, subs) in enumerate(group):
            y = sign * (height / 2 + step * (i + 1))
            edge = sign * height / 2
            x_pub = x[pub] - 0.15 - 0.1 * i
            x_subs = [x[s] + 0.15 + 0.1 * i for s in subs]
            ax.plot([min(x_pub, *x_subs), max(x_pub, *x_subs)], [y, y], color=colour, lw=1.2)
            ax.plot([x_pub, x_pub], [edge, y], color=colour, lw=1.2)
            ax.plot([x_pub], [y], "o", color=colour, ms=4)
            for xs in x_subs:
                ax.annotate("", xy=(xs, edge), xytext=(xs, y),
                            arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2})
            rightward = min(x_subs) > x_pub
            ax.text(x_pub + (0.08 if rightward else -0.08), y + 0.04, topics, fontsize=7.5,
                    color=colour, ha="left" if rightward else "right", va="bottom")
    ax.set_xlim(-width, x[order[-1]] + width)
    ax.set_ylim(-(height / 2 + step * (len(down) + 1)), height / 2 + step * (len(up) + 1))
    ax.set_title("The node graph of a simulated run: a dot is the publisher, arrows the "
                 "subscribers (above: forward, below: feedback; /clock left out)", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"Date": None} if path.suffix == ".svg" else {}
    fig.savefig(path, bbox_inches="tight", metadata=meta)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``--out FILE`` (.svg or .png; an existing file only with ``--force``)."""
    ap = argparse.ArgumentParser(prog="python -m boom_bringup.graph_picture",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="the picture file (.svg or .png)")
    ap.add_argument("--force", action="store_true", help="replace the file if it exists")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.suffix not in (".svg", ".png"):
        print(f"graph_picture: error: --out {args.out!r}: must end in .svg or .png",
              file=sys.stderr)
        return 2
    if (out.exists() or out.is_symlink()) and not (args.force and out.is_file()
                                                   and not out.is_symlink()):
        what = "exists" if out.is_file() and not out.is_symlink() else "is not a regular file"
        print(f"graph_picture: error: --out {args.out!r} {what}; allowed: a new file, or an "
              "existing regular file with --force", file=sys.stderr)
        return 2
    nodes = list(registry.GRAPH)
    draw(nodes, out)
    print(f"graph_picture: wrote {out} ({len(nodes)} nodes, {len(edges(nodes))} topics)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
