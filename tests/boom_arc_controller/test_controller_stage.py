"""Tests of boom_arc_controller.controller_stage: the controller node's rules per period, no ROS."""

from __future__ import annotations

import math

import pytest

from boom_arc_controller.bumpless_switch import BumplessSwitch, LawConfig
from boom_arc_controller.controller_stage import VALVE_NOT_APPLIED, ControllerStage
from boom_arc_controller.controllers import ArcConfig, PiConfig
from boom_arc_controller.setpoint import SetpointSample
from boom_model.nominal_model import HydraulicModel

DT = 0.0005
P_LOAD_PA = 2.0e5


def _sp(k: int) -> SetpointSample:
    w = 2.0 * math.pi * 0.5
    t = k * DT
    a = 0.005
    return SetpointSample(a * math.sin(w * t), a * w * math.cos(w * t),
                          -a * w * w * math.sin(w * t), -a * w ** 3 * math.cos(w * t), 0.0)


def _y(k: int) -> float:
    return 0.9 * float(_sp(k).position_m)  # the cylinder lags the setpoint: a real tracking error


def _stage(controller: str = "arc") -> ControllerStage:
    return ControllerStage(LawConfig(controller=controller), DT)


def _theta(stage: ControllerStage) -> list[float]:
    return list(stage.law.controller.theta_hat)  # type: ignore[attr-defined]


@pytest.mark.parametrize("controller", ["arc", "pi", "passive"])
def test_run_commands_the_law_bit_for_bit(controller: str) -> None:
    stage = _stage(controller)
    twin = BumplessSwitch(LawConfig(controller=controller), DT)
    for k in range(500):
        c = stage.run(_sp(k), _y(k), P_LOAD_PA)
        assert c.voltage_v == twin.step(_sp(k), _y(k), P_LOAD_PA)
        assert c.enabled and not c.entered_hold and not c.reengaged
        assert stage.shadow_v == c.voltage_v
    assert stage.mode == "active"


def test_a_hold_is_zero_volts_freezes_the_law_and_reports_its_entry_once() -> None:
    stage = _stage()
    for k in range(400):
        stage.run(_sp(k), _y(k), P_LOAD_PA)
    theta = _theta(stage)
    first = stage.hold_period("setpoint stale")
    assert (first.voltage_v, first.enabled, first.saturated) == (0.0, False, False)
    assert first.entered_hold and stage.mode == "hold" and stage.hold.reason == "setpoint stale"
    for k in range(400, 600):
        c = stage.hold_period("state bad", None, _y(k), P_LOAD_PA)
        assert c.voltage_v == 0.0 and not c.entered_hold
    assert _theta(stage) == theta
    assert stage.hold.holds == 1


def test_the_first_good_period_after_a_hold_reengages_from_zero_volts() -> None:
    stage = _stage()
    twin = BumplessSwitch(LawConfig(), DT)
    for k in range(400):
        stage.run(_sp(k), _y(k), P_LOAD_PA)
        twin.step(_sp(k), _y(k), P_LOAD_PA)
    for k in range(400, 500):
        stage.hold_period("roll stale", None, _y(k), P_LOAD_PA)
        twin.hold_step(None, _y(k), P_LOAD_PA)
    c = stage.run(_sp(500), _y(500), P_LOAD_PA)
    twin.reengage(0.0)
    assert c.reengaged and c.enabled and stage.mode == "active"
    assert c.voltage_v == twin.step(_sp(500), _y(500), P_LOAD_PA)
    assert not stage.run(_sp(501), _y(501), P_LOAD_PA).reengaged
    assert stage.hold.reengages == 1


def test_the_driver_not_applying_our_commands_is_monitor_until_it_applies_again() -> None:
    stage = _stage()
    for k in range(300):
        stage.sent(k, stage.run(_sp(k), _y(k), P_LOAD_PA))
    theta = _theta(stage)
    assert stage.applied(12345, False) is False  # not a stamp of ours: ignored
    assert not stage.valve_not_applied
    assert stage.applied(299, False) is True  # our last command was not applied: warn once
    assert stage.applied(298, False) is False
    assert stage.valve_not_applied
    for k in range(300, 400):
        c = stage.run(_sp(k), _y(k), P_LOAD_PA)
        stage.sent(k, c)
        # 0 V, but enabled = true: the driver may apply again at any period, from 0 V
        assert (c.voltage_v, c.enabled, c.saturated) == (0.0, True, False)
        assert c.entered_hold is (k == 300)
        assert stage.mode == "monitor" and stage.hold.reason == VALVE_NOT_APPLIED
    assert stage.shadow_v != 0.0  # what the law would command, for the status
    assert _theta(stage) == theta
    assert stage.applied(399, True) is False  # applied again
    c = stage.run(_sp(400), _y(400), P_LOAD_PA)
    assert c.reengaged and stage.mode == "active"


def test_commands_sent_with_enabled_false_are_not_matched() -> None:
    stage = _stage()
    stage.sent(7, stage.hold_period("setpoint stale"))
    assert stage.applied(7, False) is False and not stage.valve_not_applied


def test_only_the_last_64_sent_stamps_are_matched() -> None:
    stage = _stage()
    for k in range(100):
        stage.sent(k, stage.run(_sp(k), _y(k), P_LOAD_PA))
    assert stage.applied(35, False) is False  # 36..99 remembered
    assert stage.applied(36, False) is True


@pytest.mark.parametrize("controller", ["arc", "pi"])
def test_a_command_at_the_limit_is_flagged_saturated(controller: str) -> None:
    stage = _stage(controller)
    c = stage.run(_sp(100), _y(100), P_LOAD_PA)
    assert not c.saturated and 0.0 < abs(c.voltage_v) < 10.0
    # only the active law's limit narrowed: the flag must follow that law's own limit
    if controller == "pi":
        narrow = LawConfig(controller="pi", pi=PiConfig(max_voltage_v=1e-3))
    else:
        narrow = LawConfig(arc=ArcConfig(hydraulics=HydraulicModel(max_voltage_v=1e-3)))
    stage.reconfigure(narrow)
    c = stage.run(_sp(101), _y(101) - 0.004, P_LOAD_PA)  # 4 mm off: far more than 1 mV
    assert c.saturated and abs(c.voltage_v) == 1e-3
    assert not stage.hold_period("state stale").saturated


def test_a_clock_jump_holds_and_forgets_the_sent_stamps() -> None:
    stage = _stage()
    for k in range(50):
        stage.sent(k, stage.run(_sp(k), _y(k), P_LOAD_PA))
    stage.applied(49, False)
    stage.reset_after_time_jump()
    assert stage.hold.holding and stage.hold.reason == "clock jumped back"
    assert not stage.valve_not_applied
    assert stage.applied(49, False) is False  # from before the jump: not ours any more
    c = stage.run(_sp(0), _y(0), P_LOAD_PA)
    assert c.reengaged and c.enabled
