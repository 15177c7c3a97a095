"""The KCS 3-DOF MMG model of :mod:`kcs_sim.model` as CasADi expressions (for optimisers).

The same equations, term by term (``shared/reference/kcs_mmg.md``; hull, propeller, rudder,
actuator, wind 'paper' and 'blendermann', uniform ocean current, propeller revolutions), in
prime-II units and the same state layout ``[u_nd, v_nd, r_nd, x_L, y_L, psi_rad, delta_rad]``.
Every number comes from :mod:`kcs_sim.model`'s folded constants (themselves from
:mod:`kcs_sim.constants`), so a changed coefficient changes both models at once;
``tests/unit/test_model_casadi.py`` checks the derivative against the compiled one.

Branches of the compiled model become ``if_else`` (gamma_R with the sign of beta_P, the
Blendermann bow/stern coefficients, "no wind force" of the paper model in still air), and the
actuator's saturations ``fmin``/``fmax``: the expressions are exact, their derivatives
piecewise. Valid where the compiled model is (u_nd > ``U_MIN_ND``); no domain checks here.
"""

from typing import Tuple

import casadi as ca

from kcs_sim import constants as c
from kcs_sim import model as m

#: Inputs of :func:`derivative_function` after the state, in ``derivative_nd``'s order.
INPUT_NAMES = ("delta_c_rad", "wind_speed_nd", "wind_to_rad", "current_speed_nd",
               "current_to_rad", "propeller_rps")
Sym = ca.SX


def hull_nd(u: Sym, v: Sym, r: Sym) -> Tuple[Sym, Sym, Sym, Sym]:
    """X_H', Y_H', N_H' and beta = atan(-v'/u') (Yoshimura and Masumoto 2012, u' > 0)."""
    b = ca.atan(-v / u)
    b2, r2, br = b * b, r * r, b * r
    x_h = c.X0 * u * u + c.XBB * b2 + c.XBR_MINUS_MY * br + c.XRR * r2 + c.XBBBB * b2 * b2
    y_h = (b * (c.YB + c.YBBB * b2) + r * (c.YR_MINUS_MX + c.YRRR * r2)
           + br * (c.YBBR * b + c.YBRR * r))
    n_h = (b * (c.NB + c.NBBB * b2) + r * (c.NR + c.NRRR * r2)
           + br * (c.NBBR * b + c.NBRR * r))
    return x_h, y_h, n_h, b


def rudder_nd(u: Sym, v: Sym, r: Sym, b: Sym, kt: Sym, c_jet: Sym, delta: Sym
              ) -> Tuple[Sym, Sym, Sym]:
    """X_R', Y_R', N_R' (sheet "Rudder forces"): u' sqrt(1 + 8 K_T/(pi J^2)) written as
    sqrt(u'^2 + c_jet K_T), and U_R^2 sin(alpha_R) = U_R (u_R sin delta + v_R cos delta)."""
    sd, cd = ca.sin(delta), ca.cos(delta)
    jet = u + c.KAPPA_R * (ca.sqrt(u * u + c_jet * kt) - u)
    u_r = m._UR_FACTOR * ca.sqrt(c.ETA_R * jet * jet + (1.0 - c.ETA_R) * u * u)
    gamma = ca.if_else(b - c.XP_ND * r > 0.0, c.GAMMA_R_POS, c.GAMMA_R_NEG)
    v_r = gamma * (v + c.LR_ND * r)
    f_n = m._FN_FACTOR * ca.sqrt(u_r * u_r + v_r * v_r) * (u_r * sd + v_r * cd)
    return m._XR_FACTOR * f_n * sd, m._YR_FACTOR * f_n * cd, m._NR_FACTOR * f_n * cd


def wind_paper_nd(u_rw: Sym, v_rw: Sym) -> Tuple[Sym, Sym, Sym]:
    """Paper model (sec. 5.3): X_W' = A_X q cos(gamma_w) = -_WX u_rw U_rw, Y_W', N_W' = Y_W'/2."""
    u_rel = ca.sqrt(u_rw * u_rw + v_rw * v_rw)
    y_w = -m._WY * v_rw * u_rel
    return -m._WX * u_rw * u_rel, y_w, 0.5 * y_w


def wind_blendermann_nd(u_rw: Sym, v_rw: Sym) -> Tuple[Sym, Sym, Sym]:
    """Blendermann (1994) container ship loaded: CX = -CD_lAF cos(g)/den, CY = CD_t sin(g)/den,
    CN = (s_L/L_oa - 0.18 (|g| - pi/2)) CY, den = 1 - 0.5 delta (1 - CD_l/CD_t) sin^2(2 g)."""
    v2 = u_rw * u_rw + v_rw * v_rw
    still = v2 == 0.0
    v2s = ca.if_else(still, 1.0, v2)          # keeps the unused branch finite in still air
    vr = ca.sqrt(v2s)
    sc = u_rw * v_rw / v2s
    s2c2 = 4.0 * sc * sc
    bow = u_rw >= 0.0
    cdf = ca.if_else(bow, m._B_CDF_BOW, m._B_CDF_STERN)
    inv_den = 1.0 / (1.0 - ca.if_else(bow, m._B_DEN_BOW, m._B_DEN_STERN) * s2c2)
    cx_v2 = -cdf * u_rw * vr * inv_den
    cy_v2 = -m._B_CDT * v_rw * vr * inv_den
    arm = m._B_SL + 0.18 * ca.atan2(u_rw, ca.fabs(v_rw))   # |g| - pi/2 = -atan2(u, |v|)
    keep = 1.0 - still
    return keep * m._BX * cx_v2, keep * m._BY * cy_v2, keep * m._BN * arm * cy_v2


def actuator_nd(delta: Sym, delta_c: Sym) -> Sym:
    """d(delta)/dt' = clip((clip(delta_c, +-35 deg) - delta) / T_R, +-rate cap) (sheet)."""
    dc = ca.fmin(ca.fmax(delta_c, -m._DELTA_MAX), m._DELTA_MAX)
    return ca.fmin(ca.fmax((dc - delta) * m._INV_TR, -m._RATE_MAX), m._RATE_MAX)


def _wind_nd(wind_model: str, u: Sym, v: Sym, sp: Sym, cp: Sym, an: Sym, ae: Sym,
             wind_speed_nd: Sym) -> Tuple[Sym, Sym, Sym]:
    """Wind force for the air velocity (an, ae) relative to the water, north/east [U_des]."""
    u_rw = u - (an * cp + ae * sp)
    v_rw = v - (ae * cp - an * sp)
    if wind_model == "paper":
        on = wind_speed_nd > 0.0             # calm air: no wind force (the compiled model)
        return tuple(ca.if_else(on, f, 0.0) for f in wind_paper_nd(u_rw, v_rw))
    if wind_model == "blendermann":
        return wind_blendermann_nd(u_rw, v_rw)
    raise ValueError(f"wind_model must be one of {tuple(m.WIND_MODELS)}, got {wind_model!r}")


def derivative_expr(state: Sym, delta_c_rad: Sym, wind_speed_nd: Sym = 0.0,
                    wind_to_rad: Sym = 0.0, current_speed_nd: Sym = 0.0,
                    current_to_rad: Sym = 0.0, propeller_rps: Sym = c.PROP_REV_S,
                    wind_model: str = "paper") -> Sym:
    """d(state)/dt' (7,) of :func:`kcs_sim.model.derivative_nd` as an expression.

    Mass matrix inverted as in the compiled model; Coriolis X_C' = m' v' r' + m' x_G' r'^2,
    Y_C' = -m' u' r', N_C' = -m' x_G' u' r'; kinematics over ground with the current added.
    Inputs as ``derivative_nd`` (``propeller_rps`` in rev/s; wind direction the air moves to).
    """
    u, v, r, psi, delta = state[0], state[1], state[2], state[5], state[6]
    sp, cp = ca.sin(psi), ca.cos(psi)
    nr = propeller_rps / c.PROP_REV_S        # n / n_design: J ~ 1/n, X_P' and c_jet ~ n^2
    cn, ce = current_speed_nd * ca.cos(current_to_rad), current_speed_nd * ca.sin(current_to_rad)
    an = wind_speed_nd * ca.cos(wind_to_rad) - cn
    ae = wind_speed_nd * ca.sin(wind_to_rad) - ce
    x_h, y_h, n_h, b = hull_nd(u, v, r)
    j = (m._J_PER_U / nr) * u
    kt = c.KT_A0 + c.KT_A1 * j + c.KT_A2 * j * j
    x_p = (m._XP_PER_KT * nr * nr) * kt
    x_r, y_r, n_r = rudder_nd(u, v, r, b, kt, m._C_JET * nr * nr, delta)
    x_w, y_w, n_w = _wind_nd(wind_model, u, v, sp, cp, an, ae, wind_speed_nd)
    x_tot = x_h + x_p + x_r + x_w + m._M * v * r + m._MXG * (r * r)
    y_tot = y_h + y_r + y_w - m._M * u * r
    n_tot = n_h + n_r + n_w - m._MXG * u * r
    return ca.vertcat(x_tot * m._INV_M11, m._MI22 * y_tot + m._MI23 * n_tot,
                      m._MI23 * y_tot + m._MI33 * n_tot, u * cp - v * sp + cn,
                      u * sp + v * cp + ce, r, actuator_nd(delta, delta_c_rad))


def derivative_function(wind_model: str = "paper") -> ca.Function:
    """``f(state (7,), delta_c_rad, wind_speed_nd, wind_to_rad, current_speed_nd,
    current_to_rad, propeller_rps) -> d(state)/dt' (7,)``, one ship (SX, not compiled)."""
    x = Sym.sym("state", m.STATE_SIZE)
    ins = [Sym.sym(n) for n in INPUT_NAMES]
    return ca.Function("kcs_derivative_nd", [x] + ins,
                       [derivative_expr(x, *ins, wind_model=wind_model)],
                       ["state"] + list(INPUT_NAMES), ["dstate_dt"])


def rk4_expr(state: Sym, delta_c_rad: Sym, dt_nd: float, substeps: int, **inputs) -> Sym:
    """State after ``dt_nd`` [L/U_des] of ``substeps`` classic RK4 steps, the command and the
    disturbance ``inputs`` (keywords of :func:`derivative_expr`) held (as ``step_nd``)."""
    h = dt_nd / substeps
    y = state
    for _ in range(substeps):
        k1 = derivative_expr(y, delta_c_rad, **inputs)
        k2 = derivative_expr(y + 0.5 * h * k1, delta_c_rad, **inputs)
        k3 = derivative_expr(y + 0.5 * h * k2, delta_c_rad, **inputs)
        k4 = derivative_expr(y + h * k3, delta_c_rad, **inputs)
        y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return y
