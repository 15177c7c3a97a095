"""The CasADi MMG model (kcs_sim.model_casadi) against the compiled one (kcs_sim.model).

Random states, rudder commands (beyond the +-35 deg limit too), winds (calm included),
currents and propeller revolutions inside the model's domain, both wind models:

* the derivative equals ``kcs_sim.model.derivative_nd`` to 1e-9, absolute where |f| <= 1 and
  relative above (|a - b| <= 1e-9 max(1, |b|));
* its Jacobian w.r.t. the state (CasADi's algorithmic derivative) equals central finite
  differences of the compiled model (step 1e-6, to 1e-6 max(1, |J|));
* one RK4 step of ``rk4_expr`` equals ``step_nd`` to 1e-12 (the NMPC's internal model).
"""

import math

import casadi as ca
import numpy as np
import pytest

from kcs_sim import constants as c
from kcs_sim.model import derivative_nd, step_nd
from kcs_sim.model_casadi import INPUT_NAMES, derivative_expr, derivative_function, rk4_expr

N_CASES = 300
TOL_DERIVATIVE = 1e-9
FD_STEP = 1e-6
TOL_JACOBIAN = 1e-6


def _cases(seed: int):
    """States (N, 7) and the six inputs (N,) each, in the model's domain."""
    rng = np.random.default_rng(seed)
    n = N_CASES
    s = np.column_stack((rng.uniform(0.3, 1.3, n), rng.uniform(-0.3, 0.3, n),
                         rng.uniform(-0.6, 0.6, n), rng.uniform(-50, 50, n),
                         rng.uniform(-50, 50, n), rng.uniform(-10, 10, n),
                         rng.uniform(-0.6, 0.6, n)))
    wind = rng.uniform(0.0, 3.0, n)
    wind[: n // 10] = 0.0                       # calm air: the paper model's "no wind force"
    ins = (rng.uniform(-0.9, 0.9, n), wind, rng.uniform(-math.pi, math.pi, n),
           rng.uniform(0.0, 0.2, n), rng.uniform(-math.pi, math.pi, n),
           rng.uniform(0.6, 1.2, n) * c.PROP_REV_S)
    return s, ins


def _compiled(s, ins, wind_model):
    dc, vw, bw, vc, bc, rps = ins
    return derivative_nd(s, dc, vw, bw, wind_model=wind_model, current_speed_nd=vc,
                         current_to_rad=bc, propeller_rps=rps)


@pytest.mark.parametrize("wind_model", ["paper", "blendermann"])
def test_casadi_derivative_equals_the_compiled_model(wind_model):
    s, ins = _cases(1)
    f = derivative_function(wind_model).map(N_CASES)
    got = np.asarray(f(s.T, *(np.atleast_2d(v) for v in ins))).T
    want = _compiled(s, ins, wind_model)
    err = np.abs(got - want) / np.maximum(1.0, np.abs(want))
    assert err.max() <= TOL_DERIVATIVE, f"largest error {err.max():.3g}"
    assert derivative_function(wind_model).name_in() == ["state", *INPUT_NAMES]


@pytest.mark.parametrize("wind_model", ["paper", "blendermann"])
def test_casadi_state_jacobian_matches_finite_differences_of_the_compiled_model(wind_model):
    s, ins = _cases(2)
    x = ca.SX.sym("x", 7)
    syms = [ca.SX.sym(name) for name in INPUT_NAMES]
    expr = derivative_expr(x, *syms, wind_model=wind_model)
    jac = ca.Function("state_jacobian", [x, *syms], [ca.reshape(ca.jacobian(expr, x), 49, 1)])
    got = np.asarray(jac.map(N_CASES)(s.T, *(np.atleast_2d(v) for v in ins))).T
    got = got.reshape(N_CASES, 7, 7, order="F")           # [case, output, state]
    fd = np.empty_like(got)
    for j in range(7):
        step = np.zeros(7)
        step[j] = FD_STEP
        up, down = _compiled(s + step, ins, wind_model), _compiled(s - step, ins, wind_model)
        fd[:, :, j] = (up - down) / (2.0 * FD_STEP)
    err = np.abs(got - fd) / np.maximum(1.0, np.abs(fd))
    assert err.max() <= TOL_JACOBIAN, f"largest error {err.max():.3g}"


def test_rk4_expression_equals_step_nd():
    s, ins = _cases(3)
    x = ca.SX.sym("x", 7)
    dc = ca.SX.sym("dc")
    step = ca.Function("step", [x, dc], [rk4_expr(x, dc, 0.3, 3)]).map(N_CASES)
    got = np.asarray(step(s.T, np.atleast_2d(ins[0]))).T
    want = step_nd(s, ins[0], 0.3, substeps=3)
    err = np.abs(got - want) / np.maximum(1.0, np.abs(want))
    assert err.max() <= 1e-12, f"largest error {err.max():.3g}"
