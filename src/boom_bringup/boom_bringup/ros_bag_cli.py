"""boom-bag: look into, check, record and replay-test rosbag2 bags of the boom graph.

    boom-bag info BAG                       topics, types, counts, files, recorded parameters
    boom-bag check BAG                      refuse unknown or mismatched types (exit 1)
    boom-bag replay-test BAG --out DIR [--from setpoint|roll|sensors] [--controller pi]
                         [--set [node/]name=value ...]
    boom-bag record BAG [--topics "..."] [--storage sqlite3] [ROS args...]

``replay-test`` feeds the bag's inputs of the chain to the graph's nodes in lockstep and
compares the valve commands (docs/RECORDING.md). Exit statuses: EXIT_STATUS (also in --help).
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from boom_ros_toolkit.cli_exit import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    quiet_when_output_closed,
)
from boom_tools.bag_io import BagError, check_bag_types, read_custom_data, read_parameters
from boom_tools.replay_compare import CHAINS, parse_sets, write_report

__all__ = ["EXIT_STATUS", "main"]

EXIT_STATUS = """\
exit status:
  0    done: info printed; check found no refused topic; replay-test bit for bit (or, with a
       changed controller or parameter, the comparison written)
  1    the run failed: check refused a topic; replay-test with the recorded parameters gave
       other commands; or a file could not be written
  2    bad input: arguments, values, a path that is no bag, a bag that cannot be read or
       (replay-test) has a refused topic; one line says what
  130  interrupted (Ctrl-C)
  141  the output was closed early (e.g. piped into head); nothing more is printed
"""
DEFAULT_SET_NODE = "controller"
"""The node of a --set without one (replay_compare.parse_sets)."""
DOMAIN_IDS = range(0, 233)
"""ROS 2 domain ids: 0 to 232 (the DDS port numbers of higher ones do not fit)."""


class CliError(Exception):
    """Bad command-line input: one line, exit status 2."""


def _error(text: object) -> None:
    """One line on stderr, whatever line breaks the message (e.g. a YAML error) holds."""
    print("boom-bag: error: " + " ".join(str(text).split()), file=sys.stderr)


def _info(bag: Path) -> int:
    import yaml
    from rosbags.rosbag2 import Reader

    problems = check_bag_types(bag)  # opens the bag: BagError when it cannot be read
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
    for p in problems:
        print(f"refused:    {p}")
    return 0


def _check_set_names(sets: Mapping[str, Mapping[str, Any]], chain: str) -> None:
    """Refuse a --set of a parameter the node does not have, with the nearest name.

    Nodes outside the chain are left to run_replay_test, which names the chain's nodes.
    """
    from boom_bringup import registry

    for node, values in sets.items():
        if node not in CHAINS[chain][0]:
            continue
        names = importlib.import_module(registry.node_spec(node).params_module).SCHEMA.names()
        for name in values:
            if name in names:
                continue
            close = difflib.get_close_matches(name, names, n=1)
            prefix = "" if node == DEFAULT_SET_NODE else f"{node}/"
            hint = f"; did you mean {prefix}{close[0]}?" if close else ""
            raise CliError(f"--set {node}/{name}: {node} has no parameter {name!r}{hint} "
                           f"(its parameters: {', '.join(sorted(names))})")


def _out_folder(text: str) -> tuple[Path, bool]:
    """The --out folder, created; and whether it was created here (empty, removable)."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {text!r}: exists and is not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"--out {text!r}: cannot write there ({exc.strerror or exc})") from None
    return out, created


def _replay_test(args: argparse.Namespace) -> int:
    from boom_bringup.ros_replay import run_replay_test

    if args.domain_id not in DOMAIN_IDS:
        raise CliError(f"--domain-id {args.domain_id}: allowed 0 to {DOMAIN_IDS[-1]}")
    try:
        sets = parse_sets(args.set, DEFAULT_SET_NODE)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.controller:
        sets.setdefault("controller", {})["controller"] = args.controller
    _check_set_names(sets, args.chain)
    out, created = _out_folder(args.out)
    try:
        comparison, setup = run_replay_test(Path(args.bag), args.chain, sets,
                                            Path(args.config_dir) if args.config_dir else None,
                                            args.domain_id)
    except (BagError, ValueError) as exc:
        if created:
            out.rmdir()
        raise CliError(str(exc)) from None
    changed = bool(sets)
    title = ("recorded parameters" if not changed else
             ", ".join(f"{n}/{k}={v}" for n, kv in sets.items() for k, v in kv.items()))
    report = write_report(out, comparison, title, setup)
    c = comparison
    print(f"{c.periods} periods, {c.identical} of {c.compared} commands bit-identical "
          f"({c.byte_identical} byte-identical), "
          f"max |du| {c.max_abs_diff_v:.6g} V, RMS {c.rms_diff_v:.6g} V")
    print(f"report: {report}")
    if not changed and not c.bit_for_bit:
        first = next((n for n in c.notes if n.startswith("first difference")), "")
        print("boom-bag: the recorded parameters do not reproduce the recorded commands"
              + (f" ({first})" if first else ""), file=sys.stderr)
        return EXIT_FAILED
    return 0


def _run(argv: Sequence[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="boom-bag", description=__doc__.split("\n\n")[0],
                                 epilog=EXIT_STATUS,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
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
    p.add_argument("--domain-id", type=int, default=78,
                   help=f"ROS domain of the replay, 0 to {DOMAIN_IDS[-1]} (default 78)")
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
    try:
        if not (bag / "metadata.yaml").is_file():
            raise CliError(f"{bag} is not a rosbag2 bag (no metadata.yaml)")
        if args.command == "info":
            return _info(bag)
        if args.command == "check":
            problems = check_bag_types(bag)
            for prob in problems:
                print(f"boom-bag: refused: {prob}", file=sys.stderr)
            if not problems:
                print(f"{bag}: every topic has a type this stack knows, with the same "
                      "definition")
            return EXIT_FAILED if problems else 0
        return _replay_test(args)
    except (BagError, CliError) as exc:
        _error(exc)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("\nboom-bag: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            raise
        _error(exc)
        return EXIT_FAILED




def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the boom-bag console script (exit statuses: EXIT_STATUS)."""
    return quiet_when_output_closed(lambda: _run(argv))


if __name__ == "__main__":
    sys.exit(main())
