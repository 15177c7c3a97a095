"""PD heading autopilot of the seed paper (pure core, no rclpy).

Paper eq. (7)-(8), non-dimensional (r' = r L / U_des):

    e = ssa(psi_d - psi),   de/dt = -r'   (psi_d held between guidance updates)
    delta_c = sat(Kp e - Kd r', delta_max),   Kp = 2.5, Kd = 4.0, delta_max = 35 deg

Positive rudder turns the ship to starboard (r' > 0), so a positive heading error gives a
positive rudder command. The heading error is wrapped (``ssa``) so that, e.g., psi_d = +179 deg
and psi = -179 deg is a -2 deg error, not +358 deg.
"""

import math

from kcs_common.angles import ssa
from kcs_sim.constants import RUDDER_LIMIT_RAD

KP = 2.5    #: paper Sec. 6.1 [rad rudder / rad heading error]
KD = 4.0    #: paper Sec. 6.1 [rad rudder / (rad per L/U_des)]
SATURATION_SLACK_RAD = 1e-12   #: a command this close to the limit counts as at the limit


def command_at_limit(rudder_command_rad: float, rudder_limit_rad: float) -> bool:
    """True when an applied rudder command [rad] sits at the limit [rad] (the anti-windup's
    test on a command read back, e.g. from ``ShipState.rudder_command_rad``; the slack
    absorbs the float round trip of a clipped command through a message)."""
    return abs(rudder_command_rad) >= rudder_limit_rad - SATURATION_SLACK_RAD


class PDHeadingController:
    """PD law of paper eq. (8) with saturation; keeps the last error and saturation flag."""

    def __init__(self, kp: float = KP, kd: float = KD,
                 rudder_limit_rad: float = RUDDER_LIMIT_RAD) -> None:
        for name, v in (("kp", kp), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not 0.0 < rudder_limit_rad <= RUDDER_LIMIT_RAD:
            raise ValueError(f"rudder_limit_rad must be in (0, {RUDDER_LIMIT_RAD:.4f}], got "
                             f"{rudder_limit_rad!r}")
        self.kp = float(kp)
        self.kd = float(kd)
        self.rudder_limit_rad = float(rudder_limit_rad)
        self.reset()

    def reset(self) -> None:
        """Forget the last command (the law itself is memoryless)."""
        self.heading_error_rad = 0.0
        self.saturated = False
        self.last_command_rad = 0.0

    def command(self, psi_d_rad: float, psi_rad: float, r_nd: float) -> float:
        """Rudder command delta_c [rad] for desired/actual heading [rad] and yaw rate r' [-]."""
        e = float(ssa(psi_d_rad - psi_rad))
        raw = self.kp * e - self.kd * r_nd
        lim = self.rudder_limit_rad
        delta_c = max(-lim, min(lim, raw))
        self.heading_error_rad = e
        self.saturated = command_at_limit(delta_c, lim)   # the anti-windup's one rule
        self.last_command_rad = delta_c
        return delta_c
