"""Wind keeping: the steady rudder and drift needed to hold a straight track in wind and current.

For a track due north (NED), a beam wind FROM 090 deg (starboard beam when heading north) of
each Beaufort force's mean speed, and a current flowing TO 270 deg (west), solve the steady
state of :func:`kcs_sim.model.derivative_nd` (r' = 0, the rudder held, du' = dv' = dr' = 0)
with the velocity over ground along the track (east component 0): unknowns u', v' (through
the water), the rudder angle delta and the heading psi (the crab angle). Solved with
``scipy.optimize.fsolve`` from straight running at the revolutions' steady speed.

Verdict (our rule, stated): "holds" when |delta| <= 20 deg (15 deg of the 35 deg left for
manoeuvring and gusts), "at the limit" when 20 < |delta| <= 35 deg, "cannot hold" when no
steady state exists with |delta| <= 35 deg and the ship moving ahead.

Run: ``ros2 run kcs_sim maneuvers --wind-keeping [--json]``.
"""

import math
from typing import Dict, List

import numpy as np
from scipy.optimize import fsolve

from kcs_sim import constants as c
from kcs_sim.model import U_MIN_ND, ModelDomainError, derivative_nd, steady_surge_nd

BEAUFORT_MEAN_MPS = {4: 6.7, 6: 12.3, 8: 19.0, 10: 26.5}   #: middle of each band (10: 24.5-28.4)
CURRENTS_MPS = (0.0, 0.5, 1.0)
SPEEDS_RPS = {"design": c.PROP_REV_S, "slow": 0.8}
HOLDS_DEG = 20.0


def steady_state(wind_mps: float, current_mps: float, propeller_rps: float,
                 wind_model: str = "blendermann") -> Dict[str, float]:
    """Steady straight track north in a wind FROM 090 and a current TO 270 (see module doc)."""
    wind_nd, cur_nd = wind_mps / c.U_DES_MPS, current_mps / c.U_DES_MPS
    kw = dict(wind_model=wind_model, current_speed_nd=cur_nd, current_to_rad=-math.pi / 2,
              propeller_rps=propeller_rps)
    u0 = steady_surge_nd(propeller_rps)

    def residual(x: np.ndarray) -> np.ndarray:
        u, v, delta, psi = x
        if not u > U_MIN_ND:
            return np.array([1e3, 1e3, 1e3, 1e3])
        s = np.array([u, v, 0.0, 0.0, 0.0, psi, delta])
        try:
            d = derivative_nd(s, delta, wind_nd, -math.pi / 2, **kw)
        except ModelDomainError:
            return np.array([1e3, 1e3, 1e3, 1e3])
        return np.array([d[0], d[1], d[2], d[4]])

    x, info, ok, _ = fsolve(residual, np.array([u0, 0.0, 0.0, 0.0]), full_output=True,
                            xtol=1e-12)
    u, v, delta, psi = (float(a) for a in x)
    solved = ok == 1 and float(np.max(np.abs(info["fvec"]))) < 1e-9 and u > U_MIN_ND
    delta_deg = math.degrees(delta)
    if not solved or abs(delta_deg) > math.degrees(c.RUDDER_LIMIT_RAD):
        verdict = "cannot hold"
    else:
        verdict = "holds" if abs(delta_deg) <= HOLDS_DEG else "at the limit"
    ground_n = u * math.cos(psi) - v * math.sin(psi)      # + current north (0 here)
    return {"wind_mps": wind_mps, "current_mps": current_mps, "propeller_rps": propeller_rps,
            "rudder_deg": delta_deg, "drift_deg": math.degrees(math.atan2(-v, u)),
            "crab_deg": math.degrees(psi), "speed_through_water_kn": u * c.U_DES_MPS / 0.514444,
            "speed_over_ground_kn": ground_n * c.U_DES_MPS / 0.514444, "solved": bool(solved),
            "verdict": verdict}


def report(wind_model: str = "blendermann") -> List[Dict[str, float]]:
    """Every Beaufort force x current x speed of the module doc."""
    rows = []
    for speed, rps in SPEEDS_RPS.items():
        for bft, wind in BEAUFORT_MEAN_MPS.items():
            for cur in CURRENTS_MPS:
                row = steady_state(wind, cur, rps, wind_model)
                row.update(speed=speed, beaufort=bft, wind_model=wind_model)
                rows.append(row)
    return rows


def table(rows: List[Dict[str, float]]) -> str:
    """Plain-text table of :func:`report`."""
    lines = [f"Wind keeping, track north, beam wind from 090 ({rows[0]['wind_model']}), "
             "current to 270",
             f"{'speed':<7}{'Bft':>4}{'wind m/s':>9}{'cur m/s':>8}{'rudder':>8}{'drift':>7}"
             f"{'crab':>7}{'STW kn':>8}{'SOG kn':>8}  verdict"]
    for r in rows:
        lines.append(f"{r['speed']:<7}{r['beaufort']:>4}{r['wind_mps']:>9.1f}"
                     f"{r['current_mps']:>8.1f}{r['rudder_deg']:>8.2f}{r['drift_deg']:>7.2f}"
                     f"{r['crab_deg']:>7.2f}{r['speed_through_water_kn']:>8.2f}"
                     f"{r['speed_over_ground_kn']:>8.2f}  {r['verdict']}")
    lines.append(f"(angles in deg; holds: |rudder| <= {HOLDS_DEG:g}; at the limit: <= 35; "
                 "drift through the water, crab = heading - track)")
    return "\n".join(lines)
