"""What the setpoint stage does each period: trajectory, cylinder at rest, or filter upkeep.

Pure Python, no ROS; the setpoint node (setpoint_node.SetpointNode) pairs and checks the
messages and calls one method per period, as the controller node does with
bumpless_switch.BumplessSwitch. Rules (docs/SAFETY_CONTROLLER.md):

- **Good pair, valve driven**: the generator's trajectory, through the re-engage blend when the
  valve was not driven the period before (a C³ hand-over from the cylinder, ReengageBlend).
- **Good pair, valve not driven** (the controller holds, the driver is disabled, in override
  or monitor-only): the filter keeps running, the published setpoint is the measured cylinder
  position at rest, so the controller can re-engage at any period without a jump.
- **A period the filter could not use** (no valid roll, a bad or missing cylinder state, a
  hold): the filter restarts at rest at the roll target at the next good pair
  (SetpointGenerator.restart). The model part G_m y goes on with the last good stroke (the
  valve is at null while the stage holds, so the cylinder stays where it was last measured);
  without any good stroke yet it restarts at rest as well.
- **Roll good, state missing**: the filter keeps running with the last good stroke, and then
  needs no restart.
- **Stroke limit**: a trajectory beyond ±``stroke_limit_m`` is published clipped, at rest.
- **Clock jumped back**: everything restarts (`reset`).
"""

from __future__ import annotations

from boom_arc_controller.setpoint import (
    ReengageBlend,
    SetpointConfig,
    SetpointGenerator,
    SetpointSample,
)
from boom_model.array_ops import SCALAR_OPS
from boom_model.nominal_model import SuspensionModel

__all__ = ["SetpointStage"]


class SetpointStage:
    """Owns the setpoint generator and the re-engage blend of the setpoint node.

    Args:
        dt_s: Control period (s).
        model: The suspension model G_m.
        config: Filter time constant and stroke limit.
        reengage_time_s: Length of the hand-over after the valve is driven again (s).
    """

    def __init__(self, dt_s: float, model: SuspensionModel, config: SetpointConfig,
                 reengage_time_s: float) -> None:
        self.dt_s = dt_s
        self.config = config
        self.generator = SetpointGenerator(dt_s, SCALAR_OPS, model, config)
        self.blend = ReengageBlend(reengage_time_s, dt_s)
        self.reengage_time_s = reengage_time_s
        """Length of the next hand-over (s); one under way finishes with its own."""
        self.model_stale = False
        """The model part has no good stroke to go on with: restart it at rest too."""
        self.filter_stale = False
        """The filter missed a period: restart it at the next good pair."""
        self.last_stroke_m: float | None = None
        self.disengaged = False
        """The last published trajectory was the cylinder at rest (valve not driven)."""

    def reconfigure(self, model: SuspensionModel, config: SetpointConfig,
                    reengage_time_s: float) -> None:
        """New parameters; the new generator inherits the filter state (no bump).

        A new hand-over length applies from the next hand-over; one under way finishes as
        it began.
        """
        new = SetpointGenerator(self.dt_s, SCALAR_OPS, model, config)
        new.adopt_state(self.generator)
        self.generator = new
        self.config = config
        self.reengage_time_s = reengage_time_s

    def reset(self) -> None:
        """The clock jumped back: filter, model, stroke and blend start again."""
        self.generator.reset()
        self.model_stale = self.filter_stale = True
        self.last_stroke_m = None
        self.blend.cancel()

    def stroke_measured(self, stroke_m: float) -> None:
        """A good cylinder state arrived (its stroke, m)."""
        self.last_stroke_m = float(stroke_m)

    def without_state(self) -> None:
        """A period without a good stroke: the model goes on with the last good one."""
        if self.last_stroke_m is None:
            self.model_stale = True
        else:
            self.generator.advance_model(self.last_stroke_m)

    def without_roll(self, stroke_m: float) -> None:
        """A period with a good stroke but no usable roll: the model advances, the filter not."""
        self.generator.advance_model(stroke_m)
        self.filter_stale = True

    def roll_without_state(self, roll_rad: float | None) -> bool:
        """A roll sample (None: a bad one) while the state is stale; True if the filter ran.

        With a good roll, a good stroke measured since the start (or the last `reset`) and a
        filter that has not missed a period, the filter keeps running on the last stroke (the
        valve is at null, the cylinder stays there).
        """
        if roll_rad is not None and self.last_stroke_m is not None and not self.filter_stale:
            self.generator.step(roll_rad, self.last_stroke_m)
            return True
        self.without_state()
        return False

    def held(self, filter_ran: bool = False) -> None:
        """The node published a hold; unless the filter ran this period, restart it later."""
        if not filter_ran:
            self.filter_stale = True

    def step(self, roll_rad: float, stroke_m: float, driven: bool) -> SetpointSample:
        """A good pair: the setpoint to publish (clipped to the stroke limit).

        ``driven``: the valve drives the controller's commands and the node does not hold.
        """
        gen = self.generator
        if self.filter_stale:
            gen.restart(roll_rad, stroke_m, model_at_rest=self.model_stale)
            self.filter_stale = self.model_stale = False
        traj = gen.step(roll_rad, stroke_m)
        if not driven:
            self.disengaged = True
            self.blend.cancel()
            sp = SetpointSample(stroke_m, 0.0, 0.0, 0.0, traj.disturbance_rad)
        else:
            if self.disengaged:  # driven again: hand over from the cylinder (C³)
                self.disengaged = False
                if self.blend.duration_s != self.reengage_time_s:
                    self.blend = ReengageBlend(self.reengage_time_s, self.dt_s)
                self.blend.start(stroke_m - traj.position_m, -traj.velocity_m_s,
                                 -traj.acceleration_m_s2, -traj.jerk_m_s3)
            sp = self.blend.apply(traj)
        lim = self.config.stroke_limit_m
        if abs(sp.position_m) <= lim:
            return sp
        return SetpointSample(max(min(sp.position_m, lim), -lim), 0.0, 0.0, 0.0,
                              sp.disturbance_rad)
