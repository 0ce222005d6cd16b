"""The setpoint node's parameter schema (no ROS)."""

from __future__ import annotations

from boom_arc_controller.setpoint import SetpointConfig
from boom_model.nominal_model import SuspensionModel
from boom_ros_toolkit.decimation import view_rate_param
from boom_ros_toolkit.link_auth import KEY_FILE_PARAM
from boom_ros_toolkit.schema import Param, Schema

__all__ = ["SCHEMA"]

_SM = SuspensionModel()
_SC = SetpointConfig()
_TIMEOUT = ("input timeout: 10 control periods; above the 1 ms worst timer lateness measured "
            "at 2 kHz (docs/GRAPH.md), 1/900 of the boom's 4.4 s period")
SCHEMA = Schema(
    node="setpoint",
    params=(
        Param("control_period_s", 0.0005, "control period the filter is discretised for "
              "(paper: 0.5 ms; boom_graph sets the scenario's); input stamps that do not step "
              "by it are refused", unit="s", min=1e-4, max=0.01, read_only=True),
        Param("filter_time_constant_s", _SC.filter_time_constant_s, "τ of the IMC filter "
              "Q(s) = (6τs+1)/(τs+1)^6", unit="s", min=1e-3, max=1.0),
        Param("stroke_limit_m", _SC.stroke_limit_m, "soft limit on |y_d|, inside the ±0.1 m "
              "end stops", unit="m", min=1e-3, max=0.1),
        Param("model.c0", _SM.c0, "suspension model numerator c0 (β in deg, l_d in m)",
              unit="deg/m", exclusive_min=True, min=0.0, max=1e4),
        Param("model.c1", _SM.c1, "numerator c1", unit="deg s/m", exclusive_min=True, min=0.0,
              max=1e4),
        Param("model.b0", _SM.b0, "denominator b0 = ω_n²", unit="1/s²", exclusive_min=True,
              min=0.0, max=1e3),
        Param("model.b1", _SM.b1, "denominator b1 = 2ζω_n", unit="1/s", exclusive_min=True,
              min=0.0, max=1e3),
        Param("roll_timeout_s", 0.005, f"hold when no good /boom/roll for this long ({_TIMEOUT})",
              unit="s", min=1e-3, max=1.0, read_only=True),
        Param("state_timeout_s", 0.005, "hold when no good /boom/cylinder/state for this long "
              "(same reasoning as roll_timeout_s)", unit="s", min=1e-3, max=1.0,
              read_only=True),
        Param("max_future_s", 0.005, "reject messages stamped further ahead of the node clock "
              "(the clock may lag a message by a few periods across processes)", unit="s",
              min=0.0, max=1.0),
        Param("roll_frame_id", "boom", "header.frame_id required on /boom/roll"),
        Param("state_frame_id", "boom_cylinder", "header.frame_id required on "
              "/boom/cylinder/state"),
        Param("reengage_time_s", 0.5, "hand-over from the cylinder to the roll-derived "
              "trajectory after a hold (C³ blend). 0.5 s: a 10 mm difference then needs at "
              "most 44 mm/s, a ninth of the valve's 0.41 m/s, so the ARC does not saturate",
              unit="s", min=1e-3, max=10.0),
        Param("diagnostics_every_periods", 2000, "publish /diagnostics every N periods (and at "
              "every hold or re-engage)", min=1, max=1_000_000_000),
        view_rate_param("the setpoint"),
        KEY_FILE_PARAM,
    ),
)
