"""The KCS MMG right-hand side in plain numpy/math, written as the sheets read (no numba).

A second, independent writing of :func:`kcs_sim.model.derivative_nd` for the tests (which
check the compiled kernel against it) and for a reader: every line is one line of
``shared/reference/kcs_mmg.md`` (hull, propeller, rudder, Coriolis, kinematics, actuator, the
paper's wind model) or ``shared/reference/disturbances.md`` (Blendermann 1994 wind loads,
ocean current in the relative-velocity form). No speed tricks: sin/cos and atan2 as written,
the mass matrix solved with numpy. Slow; do not step ships with it.
"""

import math
from typing import Tuple

import numpy as np

from kcs_sim import constants as c

_MASS = np.array([[c.M_ND + c.MX_ND, 0.0, 0.0],
                  [0.0, c.M_ND + c.MY_ND, c.M_ND * c.XG_ND],
                  [0.0, c.M_ND * c.XG_ND, c.IZZ_ND + c.JZZ_ND]])


def blendermann_coefficients(gamma_r_rad: float) -> Tuple[float, float, float]:
    """CX, CY, CN of Blendermann (1994), container ship loaded, KCS areas (disturbances.md).

    ``gamma_r_rad`` the relative wind angle from the bow (0 = head wind), in [-pi, pi].
    """
    g = gamma_r_rad
    cd_laf = c.BLENDERMANN_CD_LAF_BOW if abs(g) <= math.pi / 2 else c.BLENDERMANN_CD_LAF_STERN
    cd_l = cd_laf * c.KCS_WIND_AF_M2 / c.KCS_WIND_AL_M2
    den = 1.0 - 0.5 * c.BLENDERMANN_DELTA * (1.0 - cd_l / c.BLENDERMANN_CD_T) * math.sin(2 * g) ** 2
    cx = -cd_laf * math.cos(g) / den
    cy = c.BLENDERMANN_CD_T * math.sin(g) / den
    cn = (c.KCS_WIND_SL_M / c.KCS_LOA_M - 0.18 * (abs(g) - math.pi / 2)) * cy
    return cx, cy, cn


def wind_forces(model: str, u_rw: float, v_rw: float) -> Tuple[float, float, float]:
    """X_W', Y_W', N_W' for the ship's velocity over ground minus the wind's (body, U_des)."""
    u_rel = math.hypot(u_rw, v_rw)
    if model == "paper":
        gamma_w = math.atan2(-v_rw, -u_rw)
        q = u_rel * abs(u_rel) * c.RHO_AIR_KGPM3 / (
            c.RHO_WATER_KGPM3 * c.WIND_MODEL_L_M * c.WIND_MODEL_DRAFT_M)
        return (c.WIND_AX_M2 * math.cos(gamma_w) * q, c.WIND_AY_M2 * math.sin(gamma_w) * q,
                c.WIND_AY_M2 * 0.5 * math.sin(gamma_w) * q)
    if u_rel == 0.0:
        return 0.0, 0.0, 0.0
    cx, cy, cn = blendermann_coefficients(math.atan2(-v_rw, u_rw))
    k = 0.5 * c.RHO_AIR_KGPM3 * u_rel ** 2 / (0.5 * c.RHO_WATER_KGPM3 * c.L_M * c.DRAFT_M)
    return (k * c.KCS_WIND_AF_M2 * cx, k * c.KCS_WIND_AL_M2 * cy,
            k * c.KCS_WIND_AL_M2 * c.KCS_LOA_M / c.L_M * cn)


def derivative(state: np.ndarray, delta_c: float, wind_speed: float = 0.0,
               wind_to: float = 0.0, wind_model: str = "paper", current_speed: float = 0.0,
               current_to: float = 0.0, propeller_rps: float = c.PROP_REV_S) -> np.ndarray:
    """d(state)/dt' of one ship (7,), prime-II; the same inputs as ``model.derivative_nd``."""
    u, v, r, _x, _y, psi, delta = (float(s) for s in state)
    # hull (velocity through the water)
    beta = math.atan2(-v, u)
    x_h = c.X0 * u ** 2 + c.XBB * beta ** 2 + c.XBR_MINUS_MY * beta * r + c.XRR * r ** 2 \
        + c.XBBBB * beta ** 4
    y_h = c.YB * beta + c.YR_MINUS_MX * r + c.YBBB * beta ** 3 + c.YBBR * beta ** 2 * r \
        + c.YBRR * beta * r ** 2 + c.YRRR * r ** 3
    n_h = c.NB * beta + c.NR * r + c.NBBB * beta ** 3 + c.NBBR * beta ** 2 * r \
        + c.NBRR * beta * r ** 2 + c.NRRR * r ** 3
    # propeller
    j = u * c.U_DES_MPS * (1 - c.WAKE_P) / (propeller_rps * c.PROP_D_M)
    k_t = c.KT_A0 + c.KT_A1 * j + c.KT_A2 * j ** 2
    x_p = (1 - c.THRUST_DEDUCTION) * c.RHO_WATER_KGPM3 * k_t * c.PROP_D_M ** 4 \
        * propeller_rps ** 2 / (0.5 * c.RHO_WATER_KGPM3 * c.L_M * c.DRAFT_M * c.U_DES_MPS ** 2)
    # rudder
    u_r = c.EPSILON_R * (1 - c.WAKE_P) * u * math.sqrt(
        c.ETA_R * (1 + c.KAPPA_R * (math.sqrt(1 + 8 * k_t / (math.pi * j ** 2)) - 1)) ** 2
        + (1 - c.ETA_R))
    beta_p = beta - c.XP_ND * r
    gamma_r = c.GAMMA_R_POS if beta_p > 0 else c.GAMMA_R_NEG
    v_r = gamma_r * (v + c.LR_ND * r)
    alpha_r = delta - math.atan2(-v_r, u_r)
    f_n = c.RUDDER_AREA_RATIO * c.F_ALPHA * (u_r ** 2 + v_r ** 2) * math.sin(alpha_r)
    x_r = -(1 - c.T_R) * f_n * math.sin(delta)
    y_r = -(1 + c.A_H) * f_n * math.cos(delta)
    n_r = -(c.XR_ND + c.A_H * c.XH_ND) * f_n * math.cos(delta)
    # current and wind in the body frame; the ship's velocity over ground is through-water +
    # current; relative wind = over ground - wind
    u_c = current_speed * math.cos(current_to - psi)
    v_c = current_speed * math.sin(current_to - psi)
    u_w, v_w = wind_speed * math.cos(wind_to - psi), wind_speed * math.sin(wind_to - psi)
    x_w = y_w = n_w = 0.0
    if wind_model == "blendermann" or wind_speed > 0.0:
        x_w, y_w, n_w = wind_forces(wind_model, u + u_c - u_w, v + v_c - v_w)
    # Coriolis (rigid body) and the mass matrix
    rhs = np.array([x_h + x_p + x_r + x_w + c.M_ND * v * r + c.M_ND * c.XG_ND * r ** 2,
                    y_h + y_r + y_w - c.M_ND * u * r,
                    n_h + n_r + n_w - c.M_ND * c.XG_ND * u * r])
    du, dv, dr = np.linalg.solve(_MASS, rhs)
    # kinematics over ground
    dx = u * math.cos(psi) - v * math.sin(psi) + current_speed * math.cos(current_to)
    dy = u * math.sin(psi) + v * math.cos(psi) + current_speed * math.sin(current_to)
    # actuator
    d_c = min(max(delta_c, -c.RUDDER_LIMIT_RAD), c.RUDDER_LIMIT_RAD)
    d_delta = min(max((d_c - delta) / c.RUDDER_TIME_CONSTANT_ND, -c.RUDDER_RATE_MAX_ND),
                  c.RUDDER_RATE_MAX_ND)
    return np.array([du, dv, dr, dx, dy, r, d_delta])
