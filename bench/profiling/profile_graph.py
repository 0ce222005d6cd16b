"""Where a lockstep period of the one-process graph goes: a profiling aid, not a benchmark.

    .venv/bin/python -m bench.profiling.profile_graph [--duration-s 3] [--top 15] \
        [--no-intra-process]
    .venv/bin/python -m bench.profiling.profile_graph --shared-clock-ab [--repeats 3] \
        [--duration-s 3]

Default: the whole graph in lockstep in this process (boom_bringup.ros_graph.run_in_process,
test 1, ARC) under cProfile. Printed: executor events per period (``spin_once`` calls),
publications per period, the share of the profiled time spent inside rclpy's ``spin_once``
itself (take, deserialization, executor) and inside ``publish``, and the functions of this
project with the most cumulative time. cProfile slows the run about 2x; the shares, not the
absolute times, are what it tells. ``--no-intra-process``: every message through DDS, without
the in-process bus (boom_ros_toolkit.ros_intra).

``--shared-clock-ab``: an experiment, not a feature. Every sim-time node of the process
subscribes ``/clock`` (four deliveries a period). This alternates runs of the stock graph and
of one in which all those nodes' clocks hang on the first node's TimeSource (the others'
``/clock`` subscriptions destroyed: one delivery a period) and prints periods per second of
each (medians by bench.stats), unprofiled, both without the in-process bus (which sends
/clock by function call anyway). It reaches into rclpy's private ``Node._time_source``,
which is why the graph does not do it.
"""

from __future__ import annotations

import argparse
import cProfile
import itertools
import pstats
from typing import Any

import boom_bringup.ros_graph as ros_graph
from bench import stats
from bench.machine import ROOT

CONFIG = ROOT / "config"
TC1 = str(ROOT / "scenarios" / "paper_tc1.yaml")
_dom = itertools.cycle(range(80, 90))  # ROS domains 80-89: below bench.graph's and the tests'
DT = 0.0005


def _run(duration_s: float, intra_process: bool = False) -> dict[str, Any]:
    return ros_graph.run_in_process(TC1, "arc", CONFIG, duration_s=duration_s,
                                    domain_id=next(_dom), intra_process=intra_process)


def profile(duration_s: float, top: int, intra_process: bool) -> None:
    """One profiled lockstep run; print the shares and the top functions of src/."""
    prof = cProfile.Profile()
    prof.enable()
    m = _run(duration_s, intra_process)
    prof.disable()
    periods = m["periods"]
    stats = pstats.Stats(prof)
    total = max(stats.total_tt, 1e-9)  # type: ignore[attr-defined]
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]

    def builtin(name: str) -> tuple[int, float]:
        calls, tt = 0, 0.0
        for (_, _, fn), (_, nc, t, _, _) in raw.items():
            if fn == f"<built-in method rclpy._rclpy_pybind11.{name}>":
                calls, tt = calls + nc, tt + t
        return calls, tt

    spins, spin_tt = builtin("spin_once")
    pubs, pub_tt = builtin("publish")
    print(f"lockstep, one process, {periods} periods under cProfile "
          f"({m['cycles_per_s']:.0f} periods/s profiled)")
    print(f"executor events per period (spin_once calls): {spins / periods:.1f}; "
          f"publications per period: {pubs / periods:.1f}")
    rest = 100 * (1 - (spin_tt + pub_tt) / total)
    print(f"share of the profiled time inside rclpy's spin_once itself: "
          f"{100 * spin_tt / total:.0f} %; inside publish: {100 * pub_tt / total:.0f} %; "
          f"everything else (our callbacks, message classes, rclpy's Python): {rest:.0f} %")
    print(f"\nthe {top} functions of src/ with the most cumulative time:")
    stats.sort_stats("cumulative").print_stats(str(ROOT / "src"), top)


def _share_clock(graph: Any) -> None:
    owner = None
    for node in graph.nodes.values():
        source = node._time_source
        if source._clock_sub is None:
            continue  # a wall-clock node (the plant)
        if owner is None:
            owner = source
            continue
        node.destroy_subscription(source._clock_sub)
        source._clock_sub = None
        owner.attach_clock(node.get_clock())


def shared_clock_ab(repeats: int, duration_s: float) -> None:
    """Alternate the stock graph and the one-/clock graph; print their periods per second."""
    stock_init = ros_graph.Graph.__init__

    def shared_init(self: Any, *args: Any, **kwargs: Any) -> None:
        stock_init(self, *args, **kwargs)
        _share_clock(self)

    rates: dict[str, list[float]] = {"stock": [], "shared /clock": []}
    try:
        for _ in range(repeats):
            for label in rates:
                ros_graph.Graph.__init__ = (  # type: ignore[method-assign]
                    shared_init if label == "shared /clock" else stock_init)
                m = _run(duration_s)
                rates[label].append(m["cycles_per_s"])
                print(f"{label}: {m['cycles_per_s']:.0f} periods/s, M_e {m['Me_deg']:.5f} deg",
                      flush=True)
    finally:
        ros_graph.Graph.__init__ = stock_init  # type: ignore[method-assign]
    for label, r in rates.items():
        print(f"{label}: median {stats.median(r):.0f} periods/s "
              f"({', '.join(f'{x:.0f}' for x in r)})")


def main() -> None:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(prog="python -m bench.profiling.profile_graph",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration-s", type=float, default=3.0)
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--shared-clock-ab", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-intra-process", dest="intra_process", action="store_false")
    args = ap.parse_args()
    if args.shared_clock_ab:
        shared_clock_ab(args.repeats, args.duration_s)
    else:
        profile(args.duration_s, args.top, args.intra_process)


if __name__ == "__main__":
    main()
