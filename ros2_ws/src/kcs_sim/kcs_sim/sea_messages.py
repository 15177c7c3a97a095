"""Conversions between the sea state / current and their messages (no rclpy; SI, NED, rad).

The ship-state, path and clock conversions are in :mod:`kcs_common.messages`; these live with
the sea model because reading a SeaState message validates it with :mod:`kcs_sim.sea`.
"""
from __future__ import annotations

import math

from kcs_common.angles import ssa
from kcs_common.messages import FRAME_NED, seconds_to_stamp
from kcs_sim.sea import parse_sea_state


def sea_state_msg(sea, time_s: float = 0.0):
    """kcs_interfaces/SeaState (SI, NED, rad) from a :class:`kcs_sim.sea.SeaState`."""
    from kcs_interfaces.msg import SeaState as SeaStateMsg

    w, g, cur = sea.wind, sea.wind.gust, sea.current
    msg = SeaStateMsg()
    msg.header.stamp = seconds_to_stamp(time_s)
    msg.header.frame_id = FRAME_NED
    msg.name = sea.name
    msg.wind_model = w.model
    msg.wind_speed_mps = float(w.speed_mps)
    msg.wind_from_direction_rad = math.radians(w.from_deg)
    msg.gust_model = g.model
    msg.gust_std_mps = -1.0 if g.std_mps is None else float(g.std_mps)
    msg.gust_time_constant_s = float(g.time_constant_s)
    msg.gust_direction_std_rad = math.radians(g.direction_std_deg)
    msg.gust_seed = int(g.seed)
    msg.current_speed_mps = float(cur.speed_mps)
    msg.current_to_direction_rad = math.radians(cur.to_deg)
    msg.tidal_amplitude_mps = float(cur.tidal_amplitude_mps)
    msg.tidal_period_s = float(cur.tidal_period_s)
    msg.tidal_phase_rad = math.radians(cur.tidal_phase_deg)
    msg.propeller_rps = float(sea.propeller_rps)
    return msg


def sea_state_from_msg(msg):
    """A validated :class:`kcs_sim.sea.SeaState` from the message; SeaStateError naming the
    field when a value is bad (non-finite, out of range, unknown model)."""

    deg = math.degrees
    gust = {"model": msg.gust_model, "time_constant_s": msg.gust_time_constant_s,
            "direction_std_deg": deg(msg.gust_direction_std_rad), "seed": int(msg.gust_seed)}
    if msg.gust_std_mps >= 0.0 or not math.isfinite(msg.gust_std_mps):
        gust["std_mps"] = msg.gust_std_mps
    return parse_sea_state({
        "name": msg.name,
        "wind": {"model": msg.wind_model, "speed_mps": msg.wind_speed_mps,
                 "from_deg": _deg_in_range(msg.wind_from_direction_rad), "gust": gust},
        "current": {"speed_mps": msg.current_speed_mps,
                    "to_deg": _deg_in_range(msg.current_to_direction_rad),
                    "tidal_amplitude_mps": msg.tidal_amplitude_mps,
                    "tidal_period_s": msg.tidal_period_s,
                    "tidal_phase_deg": _deg_in_range(msg.tidal_phase_rad)},
        "propeller_rps": msg.propeller_rps}, "SeaState message")


def _deg_in_range(angle_rad: float) -> float:
    """Degrees in [-180, 180) of a finite angle (a non-finite one passes through, to be
    refused by the validation with its field named)."""
    return math.degrees(ssa(angle_rad)) if math.isfinite(angle_rad) else angle_rad


def current_msg(speed_mps: float, to_rad: float, time_s: float):
    """kcs_interfaces/Current sample (NED): a signed speed is turned into speed >= 0."""
    from kcs_interfaces.msg import Current

    msg = Current()
    msg.header.stamp = seconds_to_stamp(time_s)
    msg.header.frame_id = FRAME_NED
    msg.speed_mps = float(abs(speed_mps))
    msg.to_direction_rad = float(ssa(to_rad + (math.pi if speed_mps < 0.0 else 0.0)))
    return msg
