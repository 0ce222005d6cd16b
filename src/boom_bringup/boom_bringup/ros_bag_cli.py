"""boom-bag: look into, check, record and replay-test rosbag2 bags of the boom graph.

    boom-bag info BAG                       topics, types, counts, files, recorded parameters
    boom-bag check BAG                      refuse unknown or mismatched types (exit 1)
    boom-bag replay-test BAG --out DIR [--from setpoint|roll|sensors] [--controller pi]
                         [--set [node/]name=value ...]
    boom-bag record BAG [--topics "..."] [--storage sqlite3] [ROS args...]

``replay-test`` feeds the bag's inputs of the chain to the graph's nodes in lockstep and
compares the valve commands (docs/RECORDING.md). Exit status: 0 = bit for bit (or, with a
changed controller or parameter, the comparison was written), 1 = the recorded parameters gave
different commands, 2 = bad arguments or a bag that is refused.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from boom_tools.bag_io import BagError, check_bag_types, read_custom_data, read_parameters
from boom_tools.replay_compare import CHAINS, parse_sets, write_report

__all__ = ["main"]


def _info(bag: Path) -> int:
    import yaml
    from rosbags.rosbag2 import Reader

    meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
    meta = meta["rosbag2_bagfile_information"]
    reader = Reader(bag)
    reader.open()
    try:
        rows = [(c.topic, c.msgtype, c.msgcount) for c in reader.connections]
        dur = reader.duration * 1e-9 if reader.message_count else 0.0
    finally:
        reader.close()
    files = list(meta.get("relative_file_paths", []))
    print(f"bag:        {bag}")
    print(f"storage:    {meta['storage_identifier']}, metadata version {meta['version']}, "
          f"compression {meta.get('compression_mode') or 'none'}")
    print(f"files:      {len(files)} ({', '.join(files)})")
    print(f"duration:   {dur:.4f} s, {sum(r[2] for r in rows)} messages")
    width = max((len(r[0]) for r in rows), default=5)
    for topic, msgtype, n in rows:
        print(f"  {topic:<{width}}  {n:>9}  {msgtype}")
    params = read_parameters(bag)
    print("parameters: " + (", ".join(f"{k} ({len(v)})" for k, v in params.items())
                            if params else "none recorded"))
    custom = read_custom_data(bag)

    def total(key: str) -> int:
        return sum(int(x.partition("=")[2] or 0) for x in custom.get(key, "").split())

    if "boom_tools.lost" in custom:  # written by boom_tools' recorder
        print(f"lost:       {total('boom_tools.lost')} while recording (per topic the larger "
              f"of: reported by DDS {total('boom_tools.lost_reported_by_dds')}, gaps in the "
              f"publication sequence numbers {total('boom_tools.lost_sequence_gaps')})")
    for p in check_bag_types(bag):
        print(f"refused:    {p}")
    return 0


def _replay_test(args: argparse.Namespace) -> int:
    from boom_bringup.ros_replay import run_replay_test

    try:
        sets = parse_sets(args.set)
    except ValueError as exc:
        print(f"boom-bag: error: {exc}", file=sys.stderr)
        return 2
    if args.controller:
        sets.setdefault("controller", {})["controller"] = args.controller
    try:
        comparison, setup = run_replay_test(Path(args.bag), args.chain, sets,
                                            Path(args.config_dir) if args.config_dir else None,
                                            args.domain_id)
    except (BagError, ValueError) as exc:
        print(f"boom-bag: error: {exc}", file=sys.stderr)
        return 2
    changed = bool(sets)
    title = ("recorded parameters" if not changed else
             ", ".join(f"{n}/{k}={v}" for n, kv in sets.items() for k, v in kv.items()))
    report = write_report(Path(args.out), comparison, title, setup)
    c = comparison
    print(f"{c.periods} periods, {c.identical} of {c.compared} commands bit-identical "
          f"({c.byte_identical} byte-identical), "
          f"max |du| {c.max_abs_diff_v:.6g} V, RMS {c.rms_diff_v:.6g} V")
    print(f"report: {report}")
    if not changed and not c.bit_for_bit:
        first = next((n for n in c.notes if n.startswith("first difference")), "")
        print("boom-bag: the recorded parameters do not reproduce the recorded commands"
              + (f" ({first})" if first else ""), file=sys.stderr)
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the boom-bag console script."""
    ap = argparse.ArgumentParser(prog="boom-bag", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="topics, types, counts, files, parameters")
    p.add_argument("bag")
    p = sub.add_parser("check", help="refuse unknown or mismatched message types")
    p.add_argument("bag")
    p = sub.add_parser("replay-test", help="replay the bag through the controller chain")
    p.add_argument("bag")
    p.add_argument("--out", required=True, help="folder for report.md/json, commands.csv")
    p.add_argument("--from", dest="chain", choices=sorted(CHAINS), default="setpoint",
                   help="which recorded topics feed the chain (default: setpoint → controller)")
    p.add_argument("--controller", default=None, help="control law to use instead (arc, pi, "
                   "passive)")
    p.add_argument("--set", action="append", default=[], metavar="[NODE/]NAME=VALUE",
                   help="parameter override, node controller by default; repeatable")
    p.add_argument("--config-dir", default=None, help="folder of <node>.yaml (default config/)")
    p.add_argument("--domain-id", type=int, default=78)
    p = sub.add_parser("record", help="run the recorder node (Ctrl-C to stop)")
    p.add_argument("bag")
    p.add_argument("--topics", default=None)
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default=None)
    p.add_argument("ros_args", nargs=argparse.REMAINDER,
                   help="further arguments for the node, e.g. --ros-args -p ...")
    args = ap.parse_args(argv)

    if args.command == "record":
        from boom_tools.recorder_node import main as recorder_main

        extra = [a for a in args.ros_args if a != "--ros-args"]
        ros = ["--ros-args", "-p", f"bag:={args.bag}"]
        if args.topics:
            ros += ["-p", f"topics:={args.topics}"]
        if args.storage:
            ros += ["-p", f"storage:={args.storage}"]
        return recorder_main(["boom-bag", *ros, *extra])
    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        print(f"boom-bag: error: {bag} is not a rosbag2 bag (no metadata.yaml)", file=sys.stderr)
        return 2
    try:
        if args.command == "info":
            return _info(bag)
        if args.command == "check":
            problems = check_bag_types(bag)
            for prob in problems:
                print(f"boom-bag: refused: {prob}", file=sys.stderr)
            if not problems:
                print(f"{bag}: every topic has a type this stack knows, with the same "
                      "definition")
            return 1 if problems else 0
        return _replay_test(args)
    except BagError as exc:
        print(f"boom-bag: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
