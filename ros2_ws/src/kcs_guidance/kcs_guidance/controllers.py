"""Closed-loop controllers: the Controller protocol and the PD-ILOS autopilot (no rclpy).

A controller owns its waypoint progress. The runner (and the nodes) only call

    reset(waypoints_L, state_nd)      new path; the ship is at state_nd (7,)
    act(state_nd, dt_nd) -> delta_c   rudder command [rad] for the next dt_nd
    finished                          the controller's own waypoint manager is done

State layout: ``kcs_sim.model`` (u_nd, v_nd, r_nd, x_L, y_L, psi_rad, delta_rad).

PD-ILOS (paper Sec. 6.1): waypoint manager -> ILOS (Fossen 2021, Ch. 12) -> PD (paper
eq. 8). ``ILOSGuidance`` is the guidance half (the ILOS node runs it), ``PDHeadingController``
the autopilot half (the PD node runs it); ``PDILOSController`` chains the two in-process.
Defaults are the paper's: Kp 2.5, Kd 4.0, lookahead 2 L, integral gain 0.05, control period
0.3; the switching radius (2 L) is ours, the paper does not give it. ``switching_rule``
"wheel_over" (ours) passes each waypoint at its wheel-over distance instead
(``kcs_guidance.waypoints``, ``kcs_guidance.wheelover``): the ``pd_wheelover`` controller.
"""

import math
from dataclasses import asdict, dataclass, replace
from typing import Any, Dict, Optional, Protocol, runtime_checkable

import numpy as np

from kcs_guidance.ilos import ILOS, KAPPA, LOOKAHEAD_L, MAX_INTEGRAL_ANGLE_RAD
from kcs_guidance.pd import KD, KP, PDHeadingController, command_at_limit
from kcs_guidance.waypoints import (DEFAULT_FINAL_RADIUS_L, DEFAULT_SWITCH_RADIUS_L,
                                    DEFAULT_WHEEL_OVER_RUDDER_DEG, SWITCHING_RULES,
                                    PathErrors, WaypointManager, course_over_ground_rad)
from kcs_guidance.wheelover import DEFAULT_WHEEL_OVER_LAG_L
from kcs_sim.constants import RUDDER_LIMIT_RAD
from kcs_sim.model import PSI, R, U, V, X, Y
from kcs_common.state import check_state_nd

CONTROL_PERIOD_ND = 0.3   #: paper decision interval (non-dimensional time, about 5.6 s)


@runtime_checkable
class Controller(Protocol):
    """What the closed-loop runner needs from a controller (PD-ILOS, the DDPG agent, ...)."""

    name: str

    def reset(self, waypoints_L: np.ndarray, state_nd: np.ndarray) -> None:
        """Start a new path from the ship state (7,)."""

    def act(self, state_nd: np.ndarray, dt_nd: float) -> float:
        """Rudder command [rad] for state (7,), held for dt_nd."""

    @property
    def finished(self) -> bool:
        """True when the controller's own waypoint progress has reached the last waypoint."""


@dataclass(frozen=True)
class PDILOSConfig:
    """PD-ILOS parameters, defaults from the paper (Sec. 6.1) unless marked as ours.

    kp [-], kd [-] (paper eq. 8, non-dimensional); lookahead_L = Delta [L]; kappa = integral
    gain [-] (Ki = kappa / Delta); switch_radius_L [L] (ours: = lookahead); final_radius_L [L]
    (paper's 0.5 L success region); rudder_limit_rad; control_period_nd [L/U_des];
    max_integral_angle_rad (ILOS anti-windup clamp, ours); switching_rule ("acceptance": the
    circle or the normal; "wheel_over": the wheel-over distance, ours), wheel_over_rudder_deg
    [deg] (the rudder whose steady turning radius R enters R tan(theta/2)) and
    wheel_over_lag_L [L] (the lag allowance), used by "wheel_over" only.
    """

    kp: float = KP
    kd: float = KD
    lookahead_L: float = LOOKAHEAD_L
    kappa: float = KAPPA
    switch_radius_L: float = DEFAULT_SWITCH_RADIUS_L
    final_radius_L: float = DEFAULT_FINAL_RADIUS_L
    rudder_limit_rad: float = RUDDER_LIMIT_RAD
    control_period_nd: float = CONTROL_PERIOD_ND
    max_integral_angle_rad: float = MAX_INTEGRAL_ANGLE_RAD
    switching_rule: str = SWITCHING_RULES[0]
    wheel_over_rudder_deg: float = DEFAULT_WHEEL_OVER_RUDDER_DEG
    wheel_over_lag_L: float = DEFAULT_WHEEL_OVER_LAG_L

    def __post_init__(self) -> None:
        if not (math.isfinite(self.control_period_nd) and self.control_period_nd > 0.0):
            raise ValueError(f"control_period_nd must be finite and > 0, got "
                             f"{self.control_period_nd!r}")
        # the component classes check the rest; build them once to fail at construction
        PDHeadingController(self.kp, self.kd, self.rudder_limit_rad)
        ILOS(self.lookahead_L, self.kappa, self.max_integral_angle_rad)
        self.make_waypoint_manager()

    def make_waypoint_manager(self) -> WaypointManager:
        """A fresh waypoint manager with this config's switching rule and radii."""
        return WaypointManager(self.switch_radius_L, self.final_radius_L, self.switching_rule,
                               self.wheel_over_rudder_deg, self.wheel_over_lag_L)

    def to_dict(self) -> Dict[str, Any]:
        """Plain dict of the parameters (for logs and JSON)."""
        return asdict(self)


@dataclass(frozen=True)
class GuidanceOutput:
    """One ILOS guidance update: desired heading [rad], the path errors (lengths in L, course
    error included) and the integral state y_int after the update [L]."""

    desired_heading_rad: float
    errors: PathErrors
    y_int_L: float
    integrated: bool


class ILOSGuidance:
    """Waypoint manager + ILOS: the guidance half of PD-ILOS (the ILOS node runs this object).

    Per ``update``: switching and errors (``WaypointManager.update``, with the course over
    ground), psi_d from ILOS with the current integral, then the integral advances by dt_nd
    unless the *previous* rudder command was saturated (conditional integration, anti-windup;
    the previous command is what a guidance node knows, so node and in-process agree).
    """

    def __init__(self, config: Optional[PDILOSConfig] = None) -> None:
        cfg = config if config is not None else PDILOSConfig()
        self.config = cfg
        self.waypoints = cfg.make_waypoint_manager()
        self.ilos = ILOS(cfg.lookahead_L, cfg.kappa, cfg.max_integral_angle_rad)

    def reset(self, waypoints_L: np.ndarray, start_xy_L: np.ndarray) -> None:
        """New path start_xy_L -> waypoints_L [L]; the integral starts at 0."""
        self.waypoints.reset(waypoints_L, start_xy_L)
        self.ilos.reset()

    def retune(self, config: PDILOSConfig) -> None:
        """New ILOS gains (lookahead, kappa, integral clamp) from ``config``; the path, the
        active waypoint and the integral (clamped to the new limit) are kept. The switching
        rule and radii are not changed (a path was checked and set up with them)."""
        y_int_L = self.ilos.y_int_L
        self.ilos = ILOS(config.lookahead_L, config.kappa, config.max_integral_angle_rad)
        self.ilos.reset(y_int_L)
        old = self.config
        self.config = replace(config, switch_radius_L=old.switch_radius_L,
                              final_radius_L=old.final_radius_L,
                              switching_rule=old.switching_rule,
                              wheel_over_rudder_deg=old.wheel_over_rudder_deg,
                              wheel_over_lag_L=old.wheel_over_lag_L)

    @property
    def finished(self) -> bool:
        """True once the last waypoint is reached."""
        return self.waypoints.finished

    def update(self, state_nd: np.ndarray, dt_nd: float,
               previous_command_saturated: bool = False) -> GuidanceOutput:
        """Guidance for the ship state (7,) over the next ``dt_nd`` [L/U_des]."""
        s = check_state_nd(state_nd)
        chi = course_over_ground_rad(float(s[PSI]), float(s[U]), float(s[V]))
        err = self.waypoints.update(float(s[X]), float(s[Y]), course_rad=chi)
        psi_d = self.ilos.desired_heading_rad(err.path_angle_rad, err.cross_track_error_L)
        integrate = not previous_command_saturated
        if integrate:
            self.ilos.integrate(err.cross_track_error_L, dt_nd)
        return GuidanceOutput(desired_heading_rad=psi_d, errors=err, y_int_L=self.ilos.y_int_L,
                              integrated=integrate)


class PDILOSController:
    """PD heading autopilot on ILOS guidance with its own waypoint manager (paper Sec. 6.1).

    ``act``: ``ILOSGuidance.update`` (told whether the previous command was saturated), then
    delta_c from the PD law of paper eq. (8). ``status`` holds the last ``GuidanceOutput``.
    """

    name = "pd"

    def __init__(self, config: Optional[PDILOSConfig] = None, **overrides: Any) -> None:
        cfg = config if config is not None else PDILOSConfig()
        if overrides:
            cfg = PDILOSConfig(**{**asdict(cfg), **overrides})
        self.config = cfg
        self.guidance = ILOSGuidance(cfg)
        self.pd = PDHeadingController(cfg.kp, cfg.kd, cfg.rudder_limit_rad)
        self.status: Optional[GuidanceOutput] = None

    @property
    def waypoints(self) -> WaypointManager:
        """The controller's waypoint manager."""
        return self.guidance.waypoints

    @property
    def ilos(self) -> ILOS:
        """The ILOS law with its integral state."""
        return self.guidance.ilos

    def reset(self, waypoints_L: np.ndarray, state_nd: np.ndarray,
              start_xy_L: Optional[np.ndarray] = None) -> None:
        """New path; clears ILOS and PD state.

        The path is start -> waypoints with start = ``start_xy_L`` [L] if given, else the
        ship's position in ``state_nd`` (7,) (the Controller protocol's form).
        """
        s = check_state_nd(state_nd)
        start = (s[X], s[Y]) if start_xy_L is None else start_xy_L
        self.guidance.reset(waypoints_L, start)
        self.pd.reset()
        self.status = None

    @property
    def finished(self) -> bool:
        """True once the last waypoint is reached (this controller's switching rule)."""
        return self.guidance.finished

    def act(self, state_nd: np.ndarray, dt_nd: float,
            applied_command_rad: Optional[float] = None) -> float:
        """Rudder command delta_c [rad] for the ship state (7,), held for ``dt_nd``.

        The anti-windup asks whether the previous command sat at the limit
        (``command_at_limit``, the ILOS node's rule): by default this controller's own last
        answer; ``applied_command_rad`` [rad], where the caller knows the command the ship
        actually got over the last step (a late or dropped answer), instead."""
        s = check_state_nd(state_nd)
        previous = self.pd.last_command_rad if applied_command_rad is None \
            else applied_command_rad
        saturated = command_at_limit(previous, self.pd.rudder_limit_rad)
        out = self.guidance.update(s, dt_nd, previous_command_saturated=saturated)
        self.status = out
        return self.pd.command(out.desired_heading_rad, float(s[PSI]), float(s[R]))


