"""KCS 3-DOF MMG model in prime-II units: right-hand side and fixed-step RK4 stepper.

Equations: ``shared/reference/kcs_mmg.md`` (Yoshimura and Masumoto 2012 hull derivatives,
SIMMAN KCS propeller/rudder factors, Deraj et al. 2023 wind and rudder actuator; masses of the
seed paper's Table 2) and ``shared/reference/disturbances.md`` (Blendermann 1994 wind loads,
ocean current). Frames: earth NED (x north, y east, heading clockwise from north), body x
forward, y starboard. A positive rudder angle turns the ship to starboard (r > 0).

State, shape (7,) or (N, 7): ``[u_nd, v_nd, r_nd, x_L, y_L, psi_rad, delta_rad]``
(speeds in U_des, yaw rate in U_des / L, positions in ship lengths, heading and rudder angle in
rad). Time is non-dimensional (unit L / U_des, about 18.6 s). The heading is integrated as is,
never wrapped: wrap it with :func:`kcs_common.angles.ssa` where an angle in [-pi, pi) is needed.

**Ocean current** (Fossen 2021, Ch. 10.3, relative-velocity form): ``u_nd, v_nd`` are the
velocity THROUGH THE WATER; hull, propeller and rudder forces use it, and the kinematics add
the current: dx/dt = u cos psi - v sin psi + V_c cos beta_c (beta_c the direction the current
flows TO). For a uniform current these are the calm-water equations in relative velocities, so
the ground track is the calm-water track plus V_c t. The position (x_L, y_L) is over ground.
With no current, through the water and over ground are the same.

**Wind** (``wind_model``), air velocity relative to the ship's velocity over ground:
``"paper"`` (default; the paper's section 5.3 hull-windage model, ``wind_speed_nd == 0`` is
calm air with no wind force, as the paper group's code does with its wind flag off) or
``"blendermann"`` (Blendermann 1994, container ship loaded, with the estimated KCS areas of
:mod:`kcs_sim.constants`; the ship's own air drag counts also in still air).

**Speed setting**: ``propeller_rps`` the revolutions [rev/s] (design ``c.PROP_REV_S``).

Layout of this file: (1) the equations, one small function per term of the sheet; (2) the
speed tricks, in one marked section; (3) the compiled steppers; (4) the Python layer.
:mod:`kcs_sim.model_reference` is the same right-hand side in plain numpy (the tests check this
kernel against it).
"""

import math
from typing import Tuple, Union

import numpy as np
from numba import njit, prange

from kcs_sim import constants as c
from kcs_common.angles import wind_from_to_rad  # noqa: F401  (re-exported: the one conversion)
from kcs_common.state import (DELTA, PSI, R, STATE_NAMES, STATE_SI_NAMES,  # noqa: F401
                              STATE_SIZE, U, V, X, Y)

ArrayOrFloat = Union[float, np.ndarray]
OptArray = Union[None, float, np.ndarray]   #: None: the default (no current, design revolutions)


U_MIN_ND = 0.05           #: below this surge speed the MMG model is outside its domain
#: Batches of at least this many ships are stepped on all cores (numba prange; the same
#: per-ship routine, so bitwise the serial result). Smaller batches (the training env's 16
#: ships) stay on one core, where thread start-up would cost more than it saves.
PARALLEL_MIN_SHIPS = 128
MAX_SUBSTEP_ND = 0.2      #: largest RK4 sub-step (2 T_R; RK4 on the T_R lag fails above 0.28)

#: wind load models, by name -> kernel code (0 is "no wind force")
WIND_MODELS = {"paper": 1, "blendermann": 2}
_NO_WIND = 0
_PAPER = 1
_BLENDERMANN = 2
PROP_RPS_MIN = 0.2        #: lowest accepted revolutions [rev/s] (about 2.5 kn steady)

_F64 = np.dtype(np.float64)
_SHAPE1 = (STATE_SIZE,)

# --- derived constants, folded once (the compiled code freezes module globals) -------------
_M = c.M_ND
_MXG = c.M_ND * c.XG_ND
_M11 = c.M_ND + c.MX_ND                      # mass matrix [m+mx, 0, 0; 0, m+my, m xG; ...]
_M22 = c.M_ND + c.MY_ND
_M33 = c.IZZ_ND + c.JZZ_ND
_INV_DET = 1.0 / (_M22 * _M33 - _MXG * _MXG)
_MI22 = _M33 * _INV_DET
_MI23 = -_MXG * _INV_DET
_MI33 = _M22 * _INV_DET
_INV_M11 = 1.0 / _M11
_J_PER_U = c.U_DES_MPS * (1.0 - c.WAKE_P) / (c.PROP_REV_S * c.PROP_D_M)   # J / u' at design n
_XP_PER_KT = ((1.0 - c.THRUST_DEDUCTION) * c.PROP_D_M ** 4 * c.PROP_REV_S ** 2
              / (0.5 * c.L_M * c.DRAFT_M * c.U_DES_MPS ** 2))             # X_P' / K_T, design n
_UR_FACTOR = c.EPSILON_R * (1.0 - c.WAKE_P)
_FN_FACTOR = c.RUDDER_AREA_RATIO * c.F_ALPHA
_XR_FACTOR = -(1.0 - c.T_R)
_YR_FACTOR = -(1.0 + c.A_H)
_NR_FACTOR = -(c.XR_ND + c.A_H * c.XH_ND)
_WX = c.WIND_AX_M2 * c.WIND_Q_PER_U2         # paper: X_W' = _WX C_X U_rw'^2
_WY = c.WIND_AY_M2 * c.WIND_Q_PER_U2         # paper: Y_W' = _WY C_Y U_rw'^2, N_W' = _WY C_N U_rw'^2
_AIR = c.RHO_AIR_KGPM3 / c.RHO_WATER_KGPM3
_BX = _AIR * c.KCS_WIND_AF_M2 / (c.L_M * c.DRAFT_M)        # Blendermann: X_W' = _BX CX V_r'^2
_BY = _AIR * c.KCS_WIND_AL_M2 / (c.L_M * c.DRAFT_M)        # Y_W' = _BY CY V_r'^2
_BN = _BY * c.KCS_LOA_M / c.L_M                            # N_W' = _BN CN V_r'^2
_B_SL = c.KCS_WIND_SL_M / c.KCS_LOA_M                      # s_L / L_oa
_B_CDT = c.BLENDERMANN_CD_T
_B_CDF_BOW = c.BLENDERMANN_CD_LAF_BOW
_B_CDF_STERN = c.BLENDERMANN_CD_LAF_STERN
_B_DEN_BOW = 0.5 * c.BLENDERMANN_DELTA * (
    1.0 - _B_CDF_BOW * c.KCS_WIND_AF_M2 / c.KCS_WIND_AL_M2 / _B_CDT)  # 0.5 delta (1 - CD_l/CD_t)
_B_DEN_STERN = 0.5 * c.BLENDERMANN_DELTA * (
    1.0 - _B_CDF_STERN * c.KCS_WIND_AF_M2 / c.KCS_WIND_AL_M2 / _B_CDT)
_HALF_PI = 0.5 * math.pi
_DELTA_MAX = c.RUDDER_LIMIT_RAD
_RATE_MAX = c.RUDDER_RATE_MAX_ND
_INV_TR = 1.0 / c.RUDDER_TIME_CONSTANT_ND
_C_JET = 8.0 / (math.pi * _J_PER_U ** 2)   # 8 K_T / (pi J^2) = _C_JET K_T / u'^2 (design n)
_U_MIN = U_MIN_ND
_REV_MIN = PROP_RPS_MIN / c.PROP_REV_S

# status codes returned by the compiled kernels
_OK = 0
_BAD_U = 1          # input u_nd <= U_MIN_ND
_BAD_STATE = 2      # input state component not finite
_BAD_DELTA_C = 3    # rudder command not finite
_BAD_WIND_SPEED = 4
_BAD_WIND_DIR = 5
_BAD_RESULT = 6     # result not finite
_BAD_RESULT_U = 7   # result u_nd <= U_MIN_ND
_BAD_CURRENT_SPEED = 8
_BAD_CURRENT_DIR = 9
_BAD_PROP = 10

_JIT = dict(cache=True, error_model="numpy")


class ModelDomainError(ValueError):
    """The state left the MMG model's domain (u_nd <= U_MIN_ND, or a non-finite state)."""


# ============================================================================================
# (1) The equations, term by term as the sheet writes them (prime-II units)
# ============================================================================================

@njit(inline="always", **_JIT)
def _hull(u, v, r):
    """X_H', Y_H', N_H' and the drift angle beta = atan2(-v', u') (velocity through water)."""
    b = math.atan(-v / u) if u > 0.0 else math.atan2(-v, u)   # same as atan2 for u' > 0
    b2 = b * b
    r2 = r * r
    br = b * r
    x_h = c.X0 * u * u + c.XBB * b2 + c.XBR_MINUS_MY * br + c.XRR * r2 + c.XBBBB * b2 * b2
    y_h = (b * (c.YB + c.YBBB * b2) + r * (c.YR_MINUS_MX + c.YRRR * r2)
           + br * (c.YBBR * b + c.YBRR * r))
    n_h = (b * (c.NB + c.NBBB * b2) + r * (c.NR + c.NRRR * r2)
           + br * (c.NBBR * b + c.NBRR * r))
    return x_h, y_h, n_h, b


@njit(inline="always", **_JIT)
def _propeller(u, j_per_u, xp_per_kt):
    """K_T and X_P' at the revolutions n: J = u' U_des (1 - w_P) / (n D_P) = j_per_u u'."""
    j = j_per_u * u
    kt = c.KT_A0 + c.KT_A1 * j + c.KT_A2 * j * j
    return kt, xp_per_kt * kt


@njit(inline="always", **_JIT)
def _rudder(u, v, r, b, kt, c_jet, sd, cd):
    """X_R', Y_R', N_R' from the inflow u_R', v_R' and F_N' (sd, cd: sin, cos of delta).

    u' sqrt(1 + 8 K_T / (pi J^2)) = sqrt(u'^2 + c_jet K_T) for u' > 0 (no division), and
    U_R^2 sin(delta - atan2(-v_R, u_R)) = U_R (u_R sin(delta) + v_R cos(delta)).
    """
    jet = u + c.KAPPA_R * (math.sqrt(u * u + c_jet * kt) - u)
    u_r = _UR_FACTOR * math.sqrt(c.ETA_R * jet * jet + (1.0 - c.ETA_R) * u * u)
    gamma = c.GAMMA_R_POS if b - c.XP_ND * r > 0.0 else c.GAMMA_R_NEG   # beta_P = beta - x_P' r'
    v_r = gamma * (v + c.LR_ND * r)
    f_n = _FN_FACTOR * math.sqrt(u_r * u_r + v_r * v_r) * (u_r * sd + v_r * cd)
    f_n_cd = f_n * cd
    return _XR_FACTOR * f_n * sd, _YR_FACTOR * f_n_cd, _NR_FACTOR * f_n_cd


@njit(inline="always", **_JIT)
def _wind_paper(u_rw, v_rw):
    """Paper model: C_X U_rw^2 = cos(gamma_w) U_rw^2 = -u_rw U_rw, C_Y likewise, C_N = C_Y / 2."""
    u_rel = math.sqrt(u_rw * u_rw + v_rw * v_rw)
    y_w = -_WY * v_rw * u_rel
    return -_WX * u_rw * u_rel, y_w, 0.5 * y_w


@njit(inline="always", **_JIT)
def _wind_blendermann(u_rw, v_rw):
    """Blendermann (1994) loads; gamma_r = atan2(-v_rw, u_rw) from the bow (0 = head wind).

    den = 1 - 0.5 delta (1 - CD_l / CD_t) sin^2(2 gamma_r); CX = -CD_lAF cos(gamma_r) / den,
    CY = CD_t sin(gamma_r) / den, CN = (s_L / L_oa - 0.18 (|gamma_r| - pi/2)) CY.
    """
    v2 = u_rw * u_rw + v_rw * v_rw
    if v2 == 0.0:
        return 0.0, 0.0, 0.0
    vr = math.sqrt(v2)
    sc = u_rw * v_rw / v2                                        # -sin(gamma_r) cos(gamma_r)
    s2c2 = 4.0 * sc * sc                                         # sin^2(2 gamma_r)
    if u_rw >= 0.0:                                              # |gamma_r| <= 90 deg
        cdf, inv_den = _B_CDF_BOW, 1.0 / (1.0 - _B_DEN_BOW * s2c2)
    else:
        cdf, inv_den = _B_CDF_STERN, 1.0 / (1.0 - _B_DEN_STERN * s2c2)
    cx_v2 = -cdf * u_rw * vr * inv_den                           # CX V_r^2
    cy_v2 = -_B_CDT * v_rw * vr * inv_den                        # CY V_r^2
    # |gamma_r| - pi/2 = -atan2(u_rw, |v_rw|) = -atan(u_rw / |v_rw|) for v_rw != 0 (faster)
    if v_rw != 0.0:
        arm = _B_SL + 0.18 * math.atan(u_rw / abs(v_rw))
    else:
        arm = _B_SL + (0.18 * _HALF_PI if u_rw > 0.0 else -0.18 * _HALF_PI)
    cn_v2 = arm * cy_v2
    return _BX * cx_v2, _BY * cy_v2, _BN * cn_v2


@njit(inline="always", **_JIT)
def _wind(model, u, v, sp, cp, an, ae):
    """Wind force; (an, ae) the air velocity relative to the WATER (north, east), so that
    (u_rw, v_rw) = ship velocity over ground - wind velocity, in the body frame."""
    if model == _NO_WIND:
        return 0.0, 0.0, 0.0
    u_rw = u - (an * cp + ae * sp)
    v_rw = v - (ae * cp - an * sp)
    if model == _PAPER:
        return _wind_paper(u_rw, v_rw)
    return _wind_blendermann(u_rw, v_rw)


@njit(inline="always", **_JIT)
def _actuator(delta, delta_c):
    """d(delta)/dt': first order T_R, rate cap, command saturated at +-35 deg."""
    dc = min(max(delta_c, -_DELTA_MAX), _DELTA_MAX)
    return min(max((dc - delta) * _INV_TR, -_RATE_MAX), _RATE_MAX)


@njit(inline="always", **_JIT)
def _rhs(u, v, r, sp, cp, delta, sd, cd, delta_c, sea):
    """Prime-II state derivative of one ship: the sheet's equations.

    The angles come with their sines and cosines (sp, cp of psi; sd, cd of delta), see the
    speed tricks below. ``sea`` = (wind model code, air-over-water north, east [U_des],
    current north, east [U_des], J/u', X_P'/K_T, c_jet) from :func:`_sea_terms`.
    """
    model, an, ae, cn, ce, j_per_u, xp_per_kt, c_jet = sea
    x_h, y_h, n_h, b = _hull(u, v, r)
    kt, x_p = _propeller(u, j_per_u, xp_per_kt)
    x_r, y_r, n_r = _rudder(u, v, r, b, kt, c_jet, sd, cd)
    x_w, y_w, n_w = _wind(model, u, v, sp, cp, an, ae)
    # rigid-body Coriolis (added-mass parts are inside Xbr - m_y' and Yr - m_x')
    x_tot = x_h + x_p + x_r + x_w + _M * v * r + _MXG * (r * r)
    y_tot = y_h + y_r + y_w - _M * u * r
    n_tot = n_h + n_r + n_w - _MXG * u * r
    du = x_tot * _INV_M11
    dv = _MI22 * y_tot + _MI23 * n_tot      # inverse of the [m+my, m xG; m xG, Izz+Jzz] block
    dr = _MI23 * y_tot + _MI33 * n_tot
    # kinematics over ground: velocity through the water rotated to NED, plus the current
    return (du, dv, dr, u * cp - v * sp + cn, u * sp + v * cp + ce, r,
            _actuator(delta, delta_c))


@njit(inline="always", **_JIT)
def _sea_terms(model, vw, bw, vc, bc, nr):
    """Per-ship constants of a step: wind model code (0 when the paper model has no wind),
    air velocity relative to the water, current (north, east) and the propeller factors at
    revolutions nr = n / n_design (J/u' ~ 1/n, X_P'/K_T ~ n^2, c_jet ~ n^2)."""
    wn = vw * math.cos(bw)
    we = vw * math.sin(bw)
    cn = vc * math.cos(bc) if vc != 0.0 else 0.0
    ce = vc * math.sin(bc) if vc != 0.0 else 0.0
    code = _NO_WIND if (model == _PAPER and not vw > 0.0) else model
    n2 = nr * nr
    return (code, wn - cn, we - ce, cn, ce, _J_PER_U / nr, _XP_PER_KT * n2, _C_JET * n2)


# ============================================================================================
# (2) SPEED TRICKS (all of them live here; none changes the equations above)
#   - _shift: the RK4 stages rotate sin/cos of psi and delta by a Taylor series instead of
#     calling sin/cos again (truncation below 1e-17 for |e| <= 0.25);
#   - _FINGERPRINT: numba caches compiled code on disk with the module globals frozen in; a
#     changed constant must force a rebuild, so every frozen number is hashed and compared;
#   - one per-ship routine _rk4_ship and one row routine _step_row, called by the serial and
#     the prange (parallel) batch loops, which differ only in range vs prange.
# ============================================================================================

_I6, _I12, _I20, _I30, _I42, _I56, _I72, _I90, _I110, _I132 = (
    1.0 / 6.0, 1.0 / 12.0, 1.0 / 20.0, 1.0 / 30.0, 1.0 / 42.0, 1.0 / 56.0, 1.0 / 72.0,
    1.0 / 90.0, 1.0 / 110.0, 1.0 / 132.0)  # Taylor factors of sin and cos

#: every number frozen into the compiled code; a changed value forces a recompile (see end)
_FINGERPRINT = float(hash((
    _M, _MXG, _M11, _M22, _M33, _INV_DET, _MI22, _MI23, _MI33, _C_JET, _J_PER_U, _XP_PER_KT,
    _UR_FACTOR, _FN_FACTOR, _XR_FACTOR, _YR_FACTOR, _NR_FACTOR, _WX, _WY, _DELTA_MAX,
    _RATE_MAX, _INV_TR, _U_MIN, _BX, _BY, _BN, _B_SL, _B_CDT, _B_CDF_BOW, _B_CDF_STERN,
    _B_DEN_BOW, _B_DEN_STERN, _REV_MIN,
    c.X0, c.XBB, c.XBR_MINUS_MY, c.XRR, c.XBBBB, c.YB, c.YR_MINUS_MX, c.YBBB, c.YBBR, c.YBRR,
    c.YRRR, c.NB, c.NR, c.NBBB, c.NBBR, c.NBRR, c.NRRR, c.KT_A0, c.KT_A1, c.KT_A2, c.XP_ND,
    c.LR_ND, c.GAMMA_R_POS, c.GAMMA_R_NEG, c.ETA_R, c.KAPPA_R,
)) % 2 ** 52)


@njit(**_JIT)
def _compiled_fingerprint():
    return _FINGERPRINT


@njit(inline="always", **_JIT)
def _shift(s0, c0, x0, e):
    """sin(x0 + e), cos(x0 + e) from s0 = sin(x0), c0 = cos(x0); |e| > 0.25 calls sin/cos."""
    if abs(e) > 0.25:
        return math.sin(x0 + e), math.cos(x0 + e)
    e2 = e * e
    se = e * (1.0 - e2 * _I6 * (1.0 - e2 * _I20 * (1.0 - e2 * _I42 * (1.0 - e2 * _I72 * (
        1.0 - e2 * _I110)))))
    ce = 1.0 - e2 * 0.5 * (1.0 - e2 * _I12 * (1.0 - e2 * _I30 * (1.0 - e2 * _I56 * (
        1.0 - e2 * _I90 * (1.0 - e2 * _I132)))))
    return s0 * ce + c0 * se, c0 * ce - s0 * se


# ============================================================================================
# (3) Compiled steppers: input checks, RK4 of one ship, batch loops, derivative
# ============================================================================================

@njit(inline="always", **_JIT)
def _check_inputs(y, dc, vw, bw, vc, bc, nr):
    """Status code and state component for one ship's inputs, y a 7-tuple (0 when valid)."""
    k = 0
    for yk in y:
        if not math.isfinite(yk):
            return _BAD_STATE, k
        k += 1
    if not y[0] > _U_MIN:
        return _BAD_U, 0
    if not math.isfinite(dc):
        return _BAD_DELTA_C, 0
    if not (math.isfinite(vw) and vw >= 0.0):
        return _BAD_WIND_SPEED, 0
    if not math.isfinite(bw):
        return _BAD_WIND_DIR, 0
    if not math.isfinite(vc):
        return _BAD_CURRENT_SPEED, 0
    if not math.isfinite(bc):
        return _BAD_CURRENT_DIR, 0
    if not (math.isfinite(nr) and nr >= _REV_MIN):
        return _BAD_PROP, 0
    return _OK, 0


@njit(**_JIT)
def _rk4_ship(y, dc, vw, bw, vc, bc, nr, model, h, substeps):
    """Advance one ship, y a 7-tuple state, by substeps RK4 steps of h (inputs held).

    The one stepping routine, called by _step_one (single ship) and by the batch loops.
    Returns (status, state component, new state 7-tuple).
    """
    code, comp = _check_inputs(y, dc, vw, bw, vc, bc, nr)
    if code != _OK:
        return code, comp, y
    y0, y1, y2, y3, y4, y5, y6 = y
    hh = 0.5 * h
    h6 = h / 6.0
    sea = _sea_terms(model, vw, bw, vc, bc, nr)
    for _ in range(substeps):
        sp = math.sin(y5)
        cp = math.cos(y5)
        sd = math.sin(y6)
        cd = math.cos(y6)
        a0, a1, a2, a3, a4, a5, a6 = _rhs(y0, y1, y2, sp, cp, y6, sd, cd, dc, sea)
        sp1, cp1 = _shift(sp, cp, y5, hh * a5)
        sd1, cd1 = _shift(sd, cd, y6, hh * a6)
        b0, b1, b2, b3, b4, b5, b6 = _rhs(y0 + hh * a0, y1 + hh * a1, y2 + hh * a2, sp1, cp1,
                                          y6 + hh * a6, sd1, cd1, dc, sea)
        sp1, cp1 = _shift(sp, cp, y5, hh * b5)
        sd1, cd1 = _shift(sd, cd, y6, hh * b6)
        c0, c1, c2, c3, c4, c5, c6 = _rhs(y0 + hh * b0, y1 + hh * b1, y2 + hh * b2, sp1, cp1,
                                          y6 + hh * b6, sd1, cd1, dc, sea)
        sp1, cp1 = _shift(sp, cp, y5, h * c5)
        sd1, cd1 = _shift(sd, cd, y6, h * c6)
        d0, d1, d2, d3, d4, d5, d6 = _rhs(y0 + h * c0, y1 + h * c1, y2 + h * c2, sp1, cp1,
                                          y6 + h * c6, sd1, cd1, dc, sea)
        y0 += h6 * (a0 + 2.0 * (b0 + c0) + d0)
        y1 += h6 * (a1 + 2.0 * (b1 + c1) + d1)
        y2 += h6 * (a2 + 2.0 * (b2 + c2) + d2)
        y3 += h6 * (a3 + 2.0 * (b3 + c3) + d3)
        y4 += h6 * (a4 + 2.0 * (b4 + c4) + d4)
        y5 += h6 * (a5 + 2.0 * (b5 + c5) + d5)
        y6 += h6 * (a6 + 2.0 * (b6 + c6) + d6)
    y = (y0, y1, y2, y3, y4, y5, y6)
    k = 0
    for yk in y:
        if not math.isfinite(yk):
            return _BAD_RESULT, k, y
        k += 1
    if not y0 > _U_MIN:
        return _BAD_RESULT_U, 0, y
    return _OK, 0, y


@njit(**_JIT)
def _step_one(s, dc, vw, bw, vc, bc, nr, model, h, substeps, out):
    """RK4 for one ship, s and out (7,), scalar inputs; returns (status, comp)."""
    code, comp, y = _rk4_ship((s[0], s[1], s[2], s[3], s[4], s[5], s[6]), dc, vw, bw, vc, bc,
                              nr, model, h, substeps)
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = y
    return code, comp


@njit(**_JIT)
def _step_one_paper(s, dc, vw, bw, h, substeps, out):
    """_step_one with no current, the design revolutions and the paper wind (speed trick: the
    call of today's paper runs passes four arguments fewer through numba's dispatcher)."""
    code, comp, y = _rk4_ship((s[0], s[1], s[2], s[3], s[4], s[5], s[6]), dc, vw, bw, 0.0, 0.0,
                              1.0, _PAPER, h, substeps)
    out[0], out[1], out[2], out[3], out[4], out[5], out[6] = y
    return code, comp


@njit(inline="always", **_JIT)
def _at(a, i):
    """Element i of a per-ship input of length N, or its only element (shared by all ships)."""
    return a[i] if a.shape[0] > 1 else a[0]


@njit(inline="always", **_JIT)
def _step_row(i, s, dc, vw, bw, vc, bc, nr, model, h, substeps, out):
    """Advance ship i of the batch s (N, 7) into out; returns (status, comp)."""
    code, comp, y = _rk4_ship(
        (s[i, 0], s[i, 1], s[i, 2], s[i, 3], s[i, 4], s[i, 5], s[i, 6]), _at(dc, i),
        _at(vw, i), _at(bw, i), _at(vc, i), _at(bc, i), _at(nr, i), model, h, substeps)
    out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5], out[i, 6] = y
    return code, comp


@njit(**_JIT)
def _step_batch(s, dc, vw, bw, vc, bc, nr, model, h, substeps, out):
    """RK4 for every ship of s (N, 7) on one core; the inputs have length 1 (shared) or N.

    Returns (status, ship index, state component) of the first failing ship, status 0 if none.
    """
    for i in range(s.shape[0]):
        code, comp = _step_row(i, s, dc, vw, bw, vc, bc, nr, model, h, substeps, out)
        if code != _OK:
            return code, i, comp
    return _OK, 0, 0


@njit(parallel=True, **_JIT)
def _step_batch_parallel(s, dc, vw, bw, vc, bc, nr, model, h, substeps, out, codes):
    """_step_batch over the machine's cores (bitwise the serial result); codes (N, 2)."""
    for i in prange(s.shape[0]):
        codes[i, 0], codes[i, 1] = _step_row(i, s, dc, vw, bw, vc, bc, nr, model, h,
                                             substeps, out)


@njit(**_JIT)
def _deriv_batch(s, dc, vw, bw, vc, bc, nr, model, out):
    """Derivative for every ship of s (N, 7) into out; same conventions as _step_batch."""
    for i in range(s.shape[0]):
        d, w, b, cv, cb, n = _at(dc, i), _at(vw, i), _at(bw, i), _at(vc, i), _at(bc, i), \
            _at(nr, i)
        code, comp = _check_inputs((s[i, 0], s[i, 1], s[i, 2], s[i, 3], s[i, 4], s[i, 5],
                                    s[i, 6]), d, w, b, cv, cb, n)
        if code != _OK:
            return code, i, comp
        psi = s[i, 5]
        delta = s[i, 6]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5], out[i, 6] = _rhs(
            s[i, 0], s[i, 1], s[i, 2], math.sin(psi), math.cos(psi), delta, math.sin(delta),
            math.cos(delta), d, _sea_terms(model, w, b, cv, cb, n))
    return _OK, 0, 0


@njit(**_JIT)
def _wind_force_one(model, u_rw, v_rw):
    """X_W', Y_W', N_W' of one model for a relative air velocity (u_rw, v_rw) [U_des]."""
    if model == _PAPER:
        return _wind_paper(u_rw, v_rw)
    return _wind_blendermann(u_rw, v_rw)


if _compiled_fingerprint() != _FINGERPRINT:  # a cached build holds other constants: rebuild
    for _f in (_compiled_fingerprint, _rk4_ship, _step_one, _step_one_paper, _step_batch,
               _step_batch_parallel,
               _deriv_batch, _wind_force_one):
        _f.recompile()


# ============================================================================================
# (4) Python layer
# ============================================================================================

_SHARED_ZERO = np.zeros(1)
_SHARED_ONE = np.ones(1)
_SHARED_ZERO.flags.writeable = False
_SHARED_ONE.flags.writeable = False
_INPUT_NAMES = ("delta_c_rad", "wind_speed_nd", "wind_to_rad", "current_speed_nd",
                "current_to_rad", "propeller_rps")


def _raise(code: int, ship: int, comp: int, state: np.ndarray, params: Tuple) -> None:
    """Turn a kernel status into ModelDomainError / ValueError naming ship and quantity."""
    st = state.reshape(-1, STATE_SIZE)
    dc, vw, bw, vc, bc, nr = (p[0] if p.shape[0] == 1 else p[ship] for p in params)
    where = f"ship {ship}"
    simple = {_BAD_DELTA_C: f"delta_c_rad = {dc!r} is not finite",
              _BAD_WIND_SPEED: f"wind_speed_nd = {vw!r} must be finite and >= 0",
              _BAD_WIND_DIR: f"wind_to_rad = {bw!r} is not finite",
              _BAD_CURRENT_SPEED: f"current_speed_nd = {vc!r} is not finite",
              _BAD_CURRENT_DIR: f"current_to_rad = {bc!r} is not finite",
              _BAD_PROP: f"propeller_rps = {nr * c.PROP_REV_S!r} must be finite and >= "
                         f"{PROP_RPS_MIN}"}
    if code in simple:
        raise ValueError(f"{where}: {simple[code]}")
    if code == _BAD_U:
        raise ModelDomainError(
            f"{where}: u_nd = {st[ship, U]!r} <= U_MIN_ND = {U_MIN_ND}; the MMG model is "
            "only valid with the ship moving ahead")
    if code == _BAD_STATE:
        raise ModelDomainError(
            f"{where}: state {STATE_NAMES[comp]} = {st[ship, comp]!r} is not finite")
    if code == _BAD_RESULT:
        raise ModelDomainError(
            f"{where}: the step produced a non-finite {STATE_NAMES[comp]} (from u_nd = "
            f"{st[ship, U]!r}); the state left the model's domain")
    if code == _BAD_RESULT_U:
        raise ModelDomainError(
            f"{where}: the step took u_nd to or below U_MIN_ND = {U_MIN_ND} (from u_nd = "
            f"{st[ship, U]!r}); the MMG model is only valid with the ship moving ahead")
    raise RuntimeError(f"{where}: unknown model status {code}")  # pragma: no cover


def _param(x: ArrayOrFloat, n: int, name: str) -> np.ndarray:
    """A float64 1-D array of length 1 (shared) or n from a scalar or an (n,) array."""
    if type(x) is float:
        if x == 0.0:
            return _SHARED_ZERO
        return _SHARED_ONE if x == 1.0 else np.array((x,))
    if type(x) is np.ndarray and x.ndim == 1 and x.dtype == _F64 and x.flags.c_contiguous:
        a = x
    else:
        a = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    if a.shape[0] != 1 and a.shape[0] != n:
        raise ValueError(f"{name} must be a scalar or shape ({n},), got shape {np.shape(x)}")
    return a


def _model_code(wind_model: str) -> int:
    """Kernel code of a wind load model name (ValueError naming the choices)."""
    try:
        return WIND_MODELS[wind_model]
    except (KeyError, TypeError):
        raise ValueError(f"wind_model must be one of {tuple(WIND_MODELS)}, got "
                         f"{wind_model!r}") from None


def _as_states(state: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 (N, 7) view/copy of a (7,) or (N, 7) state."""
    if (type(state) is np.ndarray and state.ndim == 2 and state.dtype == _F64
            and state.flags.c_contiguous):
        s = state
    else:
        s = np.ascontiguousarray(state, dtype=np.float64)
    if s.ndim == 1 and s.shape[0] == STATE_SIZE:
        return s.reshape(1, STATE_SIZE)
    if s.ndim == 2 and s.shape[1] == STATE_SIZE:
        return s
    raise ValueError(f"state must have shape (7,) or (N, 7), got {np.shape(state)}")


def _check_step(dt_nd: float, substeps: int) -> Tuple[float, int]:
    """Validate the step; return the RK4 sub-step h = dt_nd / substeps and substeps."""
    if type(substeps) is not int:
        if isinstance(substeps, (bool, float)) or int(substeps) != substeps:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        substeps = int(substeps)
    if substeps < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    if not (dt_nd > 0.0 and math.isfinite(dt_nd)):
        raise ValueError(f"dt_nd must be finite and > 0, got {dt_nd!r}")
    h = dt_nd / substeps
    if h > MAX_SUBSTEP_ND:
        raise ValueError(
            f"dt_nd / substeps = {h:.4g} exceeds MAX_SUBSTEP_ND = {MAX_SUBSTEP_ND} (the rudder "
            f"actuator, T_R = {c.RUDDER_TIME_CONSTANT_ND}, makes RK4 inaccurate); use more "
            "substeps")
    return h, substeps


def _batch_inputs(n: int, delta_c_rad, wind_speed_nd, wind_to_rad, current_speed_nd,
                  current_to_rad, propeller_rps) -> Tuple[np.ndarray, ...]:
    """The six per-ship input arrays (length 1 or n); revolutions as n / n_design."""
    if propeller_rps is None:
        nr = _SHARED_ONE
    else:
        nr = _param(np.asarray(propeller_rps, dtype=np.float64) / c.PROP_REV_S, n,
                    "propeller_rps")
    return (_param(delta_c_rad, n, "delta_c_rad"), _param(wind_speed_nd, n, "wind_speed_nd"),
            _param(wind_to_rad, n, "wind_to_rad"),
            _SHARED_ZERO if current_speed_nd is None else
            _param(current_speed_nd, n, "current_speed_nd"),
            _SHARED_ZERO if current_to_rad is None else
            _param(current_to_rad, n, "current_to_rad"), nr)


def initial_state(u_nd: float = 1.0, x_L: float = 0.0, y_L: float = 0.0,
                  psi_rad: float = 0.0) -> np.ndarray:
    """State (7,) running straight ahead at ``u_nd`` with v = r = 0 and the rudder at 0."""
    return np.array([u_nd, 0.0, 0.0, x_L, y_L, psi_rad, 0.0], dtype=np.float64)


def derivative_nd(state: np.ndarray, delta_c_rad: ArrayOrFloat, wind_speed_nd: ArrayOrFloat = 0.0,
                  wind_to_rad: ArrayOrFloat = 0.0, *, wind_model: str = "paper",
                  current_speed_nd: OptArray = None, current_to_rad: OptArray = None,
                  propeller_rps: OptArray = None) -> np.ndarray:
    """Right-hand side d(state)/dt' of the sheet's MMG equations, for scipy's solve_ivp.

    ``state`` (7,) or (N, 7); ``delta_c_rad`` the rudder command (saturated at +-35 deg by the
    actuator); ``wind_speed_nd`` = V_w / U_des (>= 0); ``wind_to_rad`` the direction the air
    moves towards (NED, clockwise from north); ``wind_model`` "paper" or "blendermann";
    ``current_speed_nd`` = V_c / U_des and ``current_to_rad`` the direction it flows to;
    ``propeller_rps`` the revolutions [rev/s]. Returns an array shaped like ``state``.
    Raises ModelDomainError outside the model's domain, ValueError for bad inputs.
    """
    s = _as_states(state)
    params = _batch_inputs(s.shape[0], delta_c_rad, wind_speed_nd, wind_to_rad,
                           current_speed_nd, current_to_rad, propeller_rps)
    out = np.empty_like(s)
    code, ship, comp = _deriv_batch(s, *params, _model_code(wind_model), out)
    if code != _OK:
        _raise(code, ship, comp, s, params)
    return out.reshape(np.shape(state))


def step_nd(state: np.ndarray, delta_c_rad: ArrayOrFloat, dt_nd: float = 0.3,
            wind_speed_nd: ArrayOrFloat = 0.0, wind_to_rad: ArrayOrFloat = 0.0,
            substeps: int = 3, *, wind_model: str = "paper",
            current_speed_nd: OptArray = None, current_to_rad: OptArray = None,
            propeller_rps: OptArray = None) -> np.ndarray:
    """Advance the state by ``dt_nd`` (L / U_des units) with fixed-step RK4.

    ``substeps`` RK4 sub-steps of dt_nd / substeps (at most MAX_SUBSTEP_ND); the command
    ``delta_c_rad``, the wind (``wind_speed_nd`` = V_w / U_des, ``wind_to_rad`` = direction the
    air moves towards, NED; load model ``wind_model``), the current (``current_speed_nd`` =
    V_c / U_des, ``current_to_rad`` = direction it flows to; None = 0) and ``propeller_rps``
    (None = the design revolutions) are held over the step. ``state`` (7,) takes scalars; (N,
    7) takes scalars or (N,) arrays. Returns a new array shaped like ``state``; the input is
    not modified. Raises ModelDomainError if a ship is (or would end) outside the model's
    domain, ValueError for bad inputs.
    """
    if type(substeps) is int and substeps > 0 and 0.0 < dt_nd <= MAX_SUBSTEP_ND * substeps:
        h = dt_nd / substeps
    else:
        h, substeps = _check_step(dt_nd, substeps)
    if type(state) is np.ndarray and state.shape == _SHAPE1 and state.dtype == _F64:
        # single ship: one compiled call, scalars straight through, one allocation
        if (current_speed_nd is None and current_to_rad is None and propeller_rps is None
                and wind_model == "paper"):
            try:                                   # today's paper run: the short call
                dc = float(delta_c_rad)
                vw = float(wind_speed_nd)
                bw = float(wind_to_rad)
            except TypeError:
                raise ValueError("a (7,) state takes scalar " + ", ".join(_INPUT_NAMES)) \
                    from None
            out = np.empty(STATE_SIZE)
            code, comp = _step_one_paper(state, dc, vw, bw, h, substeps, out)
            if code != _OK:
                _raise(code, 0, comp, state, tuple(np.array((x,)) for x in (dc, vw, bw, 0.0,
                                                                             0.0, 1.0)))
            return out
        model = WIND_MODELS.get(wind_model) if type(wind_model) is str else None
        out = np.empty(STATE_SIZE)
        try:
            code, comp = _step_one(
                state, float(delta_c_rad), float(wind_speed_nd), float(wind_to_rad),
                0.0 if current_speed_nd is None else float(current_speed_nd),
                0.0 if current_to_rad is None else float(current_to_rad),
                1.0 if propeller_rps is None else float(propeller_rps) / c.PROP_REV_S,
                _model_code(wind_model) if model is None else model, h, substeps, out)
        except TypeError:
            raise ValueError("a (7,) state takes scalar " + ", ".join(_INPUT_NAMES)) from None
        if code != _OK:
            _raise(code, 0, comp, state, tuple(np.array((float(x),)) for x in (
                delta_c_rad, wind_speed_nd, wind_to_rad, current_speed_nd or 0.0,
                current_to_rad or 0.0, (propeller_rps or c.PROP_REV_S) / c.PROP_REV_S)))
        return out
    return _step_batched(state, delta_c_rad, wind_speed_nd, wind_to_rad, current_speed_nd,
                         current_to_rad, propeller_rps,
                         _PAPER if wind_model == "paper" else _model_code(wind_model), h,
                         substeps)


def _step_batched(state: np.ndarray, delta_c_rad, wind_speed_nd, wind_to_rad,
                  current_speed_nd, current_to_rad, propeller_rps, model: int, h: float,
                  substeps: int) -> np.ndarray:
    """step_nd of an (N, 7) batch (one core below PARALLEL_MIN_SHIPS, all cores from it)."""
    s = _as_states(state)
    n = s.shape[0]
    params = _batch_inputs(n, delta_c_rad, wind_speed_nd, wind_to_rad, current_speed_nd,
                           current_to_rad, propeller_rps)
    out = np.empty_like(s)
    if n >= PARALLEL_MIN_SHIPS:
        codes = np.empty((n, 2), dtype=np.int64)
        _step_batch_parallel(s, *params, model, h, substeps, out, codes)
        bad = np.flatnonzero(codes[:, 0])
        code, ship, comp = (_OK, 0, 0) if bad.size == 0 else \
            (int(codes[bad[0], 0]), int(bad[0]), int(codes[bad[0], 1]))
    else:
        code, ship, comp = _step_batch(s, *params, model, h, substeps, out)
    if code != _OK:
        _raise(code, ship, comp, s, params)
    return out if s is state else out.reshape(np.shape(state))


def wind_force_nd(u_rw_nd: float, v_rw_nd: float, wind_model: str = "paper"
                  ) -> Tuple[float, float, float]:
    """(X_W', Y_W', N_W') of ``wind_model`` for the ship's velocity over ground minus the
    wind velocity, body frame (u_rw_nd forward, v_rw_nd starboard) [U_des]; the kernel's own
    function (for tests and reports)."""
    return _wind_force_one(_model_code(wind_model), float(u_rw_nd), float(v_rw_nd))


def steady_surge_nd(propeller_rps: float = c.PROP_REV_S) -> float:
    """Steady straight-running speed through the water u' [U_des] at ``propeller_rps``
    (delta = 0, calm): the root of du'/dt' = 0 by bisection on (U_MIN_ND, 3)."""
    lo, hi = U_MIN_ND * 1.01, 3.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        du = derivative_nd(initial_state(mid), 0.0, propeller_rps=propeller_rps)[U]
        lo, hi = (mid, hi) if du > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


_SI_SCALE = np.array([c.U_DES_MPS, c.U_DES_MPS, 1.0 / c.TIME_SCALE_S, c.L_M, c.L_M, 1.0, 1.0])


def state_to_si(state: np.ndarray) -> np.ndarray:
    """Full-scale SI state ``[u_mps, v_mps, r_radps, x_m, y_m, psi_rad, delta_rad]``."""
    s = np.asarray(state, dtype=np.float64)
    if s.shape[-1:] != (STATE_SIZE,) or s.ndim > 2:
        raise ValueError(f"state must have shape (7,) or (N, 7), got {s.shape}")
    return s * _SI_SCALE


def state_from_si(state_si: np.ndarray) -> np.ndarray:
    """Inverse of :func:`state_to_si`: SI ``[u_mps, v_mps, r_radps, x_m, y_m, psi_rad,
    delta_rad]`` (7,) or (N, 7) to the prime-II state."""
    s = np.asarray(state_si, dtype=np.float64)
    if s.shape[-1:] != (STATE_SIZE,) or s.ndim > 2:
        raise ValueError(f"state_si must have shape (7,) or (N, 7), got {s.shape}")
    return s / _SI_SCALE
