"""A foreign node on the domain tries to drive the valve of the one-process lockstep graph.

The attacker is a node in a second rclpy Context (its own DDS participant, as another process
on the machine would be), without the link key. During paper test 1 it publishes, on every turn
of the graph's executor, one seeded message on each valve-side topic: ``/boom/valve/command``,
``/boom/valve/manual`` (the operator's input in override) and ``/boom/valve/applied`` (what the
simulated valve takes), and on each topic the command is computed from: ``/boom/roll``,
``/boom/cylinder/setpoint`` and ``/boom/cylinder/state``; it asks for the operator services and
sets the safety parameters. Its messages are of four kinds (random.Random(SEED): the same ones
on every run), stamped as the last authentic message it saw on the topic:

- untagged: an in-range value (voltage, roll, setpoint or stroke), valid, sequence and tag 0
  (what a plain ROS node sends);
- forged: random sequence and tag;
- replayed: the last authentic message it saw on that topic (on ``/manual``, where none
  passes: the controller's last command), sent again unchanged;
- tampered: the last authentic message with another value and its tag kept.

The graph's trace (roll and valve voltage of every period) must equal that of a clean run with
the same observer subscribed, every attacker message must be refused, and the counts must show
that they arrived. Every spin is bounded; there are no sleeps.
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from boom_bringup.ros_graph import Graph
from boom_msgs.msg import CylinderSetpoint, CylinderState, RollEstimate, ValveCommand
from boom_ros_toolkit.ros_qos import SUBSCRIBE_QOS as RELIABLE
from domains import domain_ids

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
TC1 = ROOT / "scenarios" / "paper_tc1.yaml"
SEED = 20261222
DURATION_S = 1.0
TOPICS: dict[str, Any] = {
    "/boom/valve/command": ValveCommand, "/boom/valve/manual": ValveCommand,
    "/boom/valve/applied": ValveCommand, "/boom/roll": RollEstimate,
    "/boom/cylinder/setpoint": CylinderSetpoint, "/boom/cylinder/state": CylinderState}
# per message type: the value the attacker sets, its range, and the frame the graph expects
_VALUE = {ValveCommand: ("voltage_v", 9.9, ""), RollEstimate: ("roll_rad", 0.05, "boom"),
          CylinderSetpoint: ("position_m", 0.05, "boom_cylinder"),
          CylinderState: ("position_m", 0.05, "boom_cylinder")}


def _fresh(kind: Any, value: float) -> Any:
    """A plausible message of ``kind`` carrying ``value`` (valid, enabled), untagged."""
    name, _, frame = _VALUE[kind]
    msg = kind(**{name: value})
    msg.header.frame_id = frame
    if kind is ValveCommand:
        msg.enabled = True
    elif kind is RollEstimate:
        msg.valid, msg.heights_m, msg.sensor_positions_m = True, [0.5, 0.5], [13.0, -13.0]
        msg.sensor_valid, msg.sensor_status = [True, True], [0, 0]
    elif kind is CylinderSetpoint:
        msg.valid = True
    else:
        msg.pressure_a_pa = msg.pressure_b_pa = 5.0e6
    return msg


def _copy(msg: Any) -> Any:
    return type(msg)(**{f: getattr(msg, f) for f in type(msg).get_fields_and_field_types()})
_domains = domain_ids(119, 4)

# (node, parameter, value the attacker asks for): each changes what the valve may do
SAFETY_SETS = (
    ("valve_driver", "use_sim_time", False),
    ("valve_driver", "max_voltage_v", 10.0),
    ("valve_driver", "deadline_s", 10.0),
    ("valve_driver", "monotonic_deadline_s", 10.0),
    ("valve_driver", "manual_deadline_s", 10.0),
    ("valve_driver", "soft_limit_m", 0.0),
    ("valve_driver", "operator_source", "services"),
    ("valve_driver", "link_key_file", ""),
    ("valve_driver", "backend", "can"),
    ("controller", "link_key_file", ""),
    ("controller", "use_sim_time", False),
    ("plant_sim", "link_key_file", ""),
    ("roll_estimator", "link_key_file", ""),
    ("setpoint", "link_key_file", ""),
)


def _value(v: Any) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)


class Attacker:
    """The foreign node: publishers on the valve topics, an observer of what passes on them."""

    def __init__(self, domain_id: int, publish: bool) -> None:
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = Node("intruder", context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.rng = random.Random(SEED)
        self.publish = publish
        self.seen: dict[str, Any] = dict.fromkeys(TOPICS)
        self.sent = dict.fromkeys(TOPICS, 0)
        self.last_period = -1
        self.pubs = {t: self.node.create_publisher(k, t, RELIABLE) for t, k in TOPICS.items()}
        for t, k in TOPICS.items():
            self.node.create_subscription(k, t, self._observer(t), RELIABLE)

    def _observer(self, topic: str) -> Any:
        def take(msg: Any) -> None:
            if msg.tag != 0:  # an authentic message (the attacker's own carry no tag or
                self.seen[topic] = msg  # a forged one, which are never re-sent as seen)
        return take

    def _message(self, topic: str) -> Any:
        rng = self.rng
        kind = rng.choice(("untagged", "forged", "replayed", "tampered"))
        # nothing authentic passes on /manual: there the attacker replays the controller's
        # command (a tag of another link)
        seen = self.seen[topic] or (self.seen["/boom/valve/command"]
                                    if topic == "/boom/valve/manual" else None)
        if kind in ("replayed", "tampered") and seen is None:
            kind = "untagged"
        name, limit, _ = _VALUE[TOPICS[topic]]
        if kind in ("untagged", "forged"):
            msg = _fresh(TOPICS[topic], rng.uniform(-limit, limit))
            if seen is not None:
                msg.header.stamp = seen.header.stamp
            if kind == "forged":
                msg.sequence, msg.tag = rng.getrandbits(64), rng.getrandbits(64)
        else:
            msg = _copy(seen)
            if TOPICS[topic] is ValveCommand:
                msg.enabled = True
            if kind == "tampered":
                setattr(msg, name, rng.uniform(-limit, limit))
        return msg

    def turn(self, period: int) -> None:
        """Take what arrived, then (when publishing) one message on each valve topic, once
        per plant period."""
        self.executor.spin_once(timeout_sec=0.0)
        if not self.publish or period == self.last_period:
            return
        self.last_period = period
        for t in TOPICS:
            msg = self._message(t)
            if msg is not None:
                self.pubs[t].publish(msg)
                self.sent[t] += 1

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


SETS_FROM_PERIOD = 200
"""The attacker asks for the parameter changes from this period on, while the boom runs."""


class ParameterAttack:
    """SetParameters requests of SAFETY_SETS, sent as each node's service is discovered."""

    def __init__(self, attacker: Attacker) -> None:
        self.clients = {(node, name): (attacker.node.create_client(
            SetParameters, f"/{node}/set_parameters"), value)
            for node, name, value in SAFETY_SETS}
        self.futures: dict[tuple[str, str], Any] = {}

    def turn(self) -> None:
        for key, (client, value) in self.clients.items():
            if key not in self.futures and client.service_is_ready():
                req = SetParameters.Request(
                    parameters=[ParameterMsg(name=key[1], value=_value(value))])
                self.futures[key] = client.call_async(req)

    def results(self) -> dict[tuple[str, str], Any]:
        missing = [k for k in self.clients if k not in self.futures or not self.futures[k].done()]
        assert not missing, f"set_parameters calls without an answer: {missing}"
        return {k: f.result().results[0] for k, f in self.futures.items()}


def _run(publish: bool) -> dict[str, Any]:
    """Paper test 1 for DURATION_S through the graph, with the attacker (or a silent observer)."""
    domain = next(_domains)
    attacker = Attacker(domain, publish)
    graph = Graph(CONFIG, {"plant_sim": {"scenario": str(TC1), "duration_s": DURATION_S}},
                  domain_id=domain)
    try:
        driver = graph.nodes["valve_driver"]
        # discovery before the first period: every attacker topic matched by the graph's
        # subscriber (applied: plant_sim; the others: valve_driver); bounded
        for _ in range(400):
            if all(p.get_subscription_count() >= 1 for p in attacker.pubs.values()):
                break
            attacker.executor.spin_once(timeout_sec=0.05)
        assert all(p.get_subscription_count() >= 1 for p in attacker.pubs.values())
        out: dict[str, Any] = {}
        sets = ParameterAttack(attacker) if publish else None

        def turn() -> bool:
            k = graph.plant.rig.k
            attacker.turn(k)
            if sets is not None and k >= SETS_FROM_PERIOD:
                sets.turn()
            return False

        graph.spin_until(turn)
        if sets is not None:  # the answers of requests sent in the last periods; bounded
            for _ in range(200):
                if all(f.done() for f in sets.futures.values()):
                    break
                graph.executor.spin_once(timeout_sec=0.01)
                attacker.executor.spin_once(timeout_sec=0.01)
            out["sets"] = sets.results()
            # after the run: by then discovery has long seen every service of the graph
            out["services"] = {n for n, _ in attacker.node.get_service_names_and_types()}
        out.update(
            roll=graph.plant.roll_trace(), valve=list(graph.plant.valve_trace),
            lost=graph.plant.lost, sent=dict(attacker.sent),
            refused_command=driver.refused["command"],
            refused_manual=driver.refused["manual"],
            refused_applied=graph.plant.refused_applied,
            refused_upstream={
                "/boom/roll": [graph.nodes["setpoint"].links.counters["roll"]],
                "/boom/cylinder/setpoint": [graph.nodes["controller"].links.counters["setpoint"]],
                "/boom/cylinder/state": [graph.nodes["setpoint"].links.counters["state"],
                                         graph.nodes["controller"].links.counters["state"],
                                         driver.refused["state"]]},
            authenticated=driver.authenticated)
        return out
    finally:
        graph.close()
        attacker.close()


def test_a_foreign_node_never_moves_the_valve() -> None:
    clean = _run(publish=False)
    attacked = _run(publish=True)
    periods = round(DURATION_S / 0.0005)
    assert len(clean["valve"]) == periods and clean["lost"] == 0
    assert attacked["authenticated"] and attacked["lost"] == 0
    # what the boom did is what it did without the attacker, bit for bit
    assert attacked["valve"] == clean["valve"]
    assert attacked["roll"] == clean["roll"]
    # the attacker's messages arrived, and each was refused
    sent = attacked["sent"]
    assert min(sent.values()) > periods // 2  # one a period, as the executor turns allow
    cmd, man = attacked["refused_command"], attacked["refused_manual"]
    assert cmd.accepted == clean["refused_command"].accepted == periods
    assert cmd.refused >= 0.9 * sent["/boom/valve/command"]
    assert man.accepted == 0 and man.refused >= 0.9 * sent["/boom/valve/manual"]
    assert attacked["refused_applied"] >= 0.9 * sent["/boom/valve/applied"]
    assert cmd.bad_tag > 0 and cmd.replayed > 0  # the replays are caught by their sequence
    assert man.bad_tag == man.refused  # a command's tag is no tag of the manual link
    # upstream: every receiver of the roll, the setpoint and the state refused them too, and
    # took every authentic one
    for topic, receivers in attacked["refused_upstream"].items():
        for got, clean_got in zip(receivers, clean["refused_upstream"][topic], strict=True):
            assert got.refused >= 0.9 * sent[topic], (topic, got)
            assert got.accepted == clean_got.accepted >= periods, (topic, got)
            assert got.bad_tag > 0 and got.replayed > 0, (topic, got)
    print(f"foreign messages sent {sent}; refused: command {cmd}, manual {man}, applied "
          f"{attacked['refused_applied']}, upstream {attacked['refused_upstream']}; "
          "parameter sets refused "
          f"{sum(not r.successful for r in attacked['sets'].values())} of "
          f"{len(attacked['sets'])}; valve trace equal to the clean run's over {periods} "
          f"periods")
    # no operator services on the domain; every safety parameter set refused, with a reason
    services = attacked["services"]
    assert "/valve_driver/get_parameters" in services
    assert "/valve_driver/enable" not in services and "/valve_driver/override" not in services
    for (node, name), result in attacked["sets"].items():
        assert not result.successful, f"{node}.{name} was changed by a foreign node"
        assert "read-only" in result.reason, (node, name, result.reason)
