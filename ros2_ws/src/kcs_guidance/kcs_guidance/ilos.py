"""Integral line-of-sight (ILOS) heading guidance (pure core, no rclpy).

Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., Wiley,
Ch. 12 (path-following guidance: lookahead-based steering and integral LOS after Borhaug,
Pavlov and Pettersen 2008; the exact section number was not checked against the book);
the same law as MSS ``GNC/ILOSpsi.m``:

    psi_d = pi_p - atan(Kp y_e + Ki y_int),          Kp = 1 / Delta,  Ki = kappa Kp
    d(y_int)/dt = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

pi_p: path-tangential angle [rad]; y_e: cross-track error [L] (> 0 to starboard of the path);
Delta: lookahead distance [L]; kappa: integral gain [-]. Time is non-dimensional (L / U_des),
so the integrator rate is in L per unit time at the design speed (Borhaug's form multiplies by
the speed U, which is 1 in these units). Forward-Euler propagation as in ILOSpsi.m.

Anti-windup: (1) the caller skips ``integrate`` while the rudder is saturated (conditional
integration; ``controllers.ILOSGuidance`` does, judged on the previous rudder command);
(2) |Ki y_int| is clamped to tan(max_integral_angle), so the integral alone never asks for
more than that crab angle (default 30 deg).

Paper values (Sec. 6.1): Delta = 2 L, "integral gain k" = 0.05, read as kappa (so
Ki = 0.025 per L).
"""

import math

from kcs_common.angles import ssa

LOOKAHEAD_L = 2.0                         #: paper Sec. 6.1
KAPPA = 0.05                              #: paper Sec. 6.1 ("integral gain k")
MAX_INTEGRAL_ANGLE_RAD = math.radians(30.0)


class ILOS:
    """ILOS guidance law with its integral state ``y_int_L``; call ``reset`` per path."""

    def __init__(self, lookahead_L: float = LOOKAHEAD_L, kappa: float = KAPPA,
                 max_integral_angle_rad: float = MAX_INTEGRAL_ANGLE_RAD) -> None:
        if not (math.isfinite(lookahead_L) and lookahead_L > 0.0):
            raise ValueError(f"lookahead_L must be finite and > 0, got {lookahead_L!r}")
        if not (math.isfinite(kappa) and kappa >= 0.0):
            raise ValueError(f"kappa must be finite and >= 0, got {kappa!r}")
        if not 0.0 < max_integral_angle_rad < 0.5 * math.pi:
            raise ValueError("max_integral_angle_rad must be in (0, pi/2), got "
                             f"{max_integral_angle_rad!r}")
        self.lookahead_L = float(lookahead_L)
        self.kappa = float(kappa)
        self.kp = 1.0 / self.lookahead_L            #: Kp [1/L]
        self.ki = self.kappa * self.kp              #: Ki [1/L]
        self.y_int_limit_L = (math.tan(max_integral_angle_rad) / self.ki if self.ki > 0.0
                              else math.inf)
        self.y_int_L = 0.0

    def reset(self, y_int_L: float = 0.0) -> None:
        """Set the integral state [L] (0 for a fresh path)."""
        self.y_int_L = max(-self.y_int_limit_L, min(self.y_int_limit_L, float(y_int_L)))

    def desired_heading_rad(self, path_angle_rad: float, cross_track_error_L: float) -> float:
        """psi_d = ssa(pi_p - atan(Kp y_e + Ki y_int)) [rad]; does not change the state."""
        return float(ssa(path_angle_rad
                         - math.atan(self.kp * cross_track_error_L + self.ki * self.y_int_L)))

    def integrate(self, cross_track_error_L: float, dt_nd: float) -> None:
        """Advance y_int by one Euler step of d(y_int)/dt = Delta y_e / (Delta^2 + (y_e + kappa
        y_int)^2) over ``dt_nd`` [L/U_des], then clamp to +-``y_int_limit_L``."""
        if self.ki == 0.0:
            return
        d = self.lookahead_L
        rate = d * cross_track_error_L / (d * d + (cross_track_error_L
                                                   + self.kappa * self.y_int_L) ** 2)
        y = self.y_int_L + dt_nd * rate
        self.y_int_L = max(-self.y_int_limit_L, min(self.y_int_limit_L, y))
