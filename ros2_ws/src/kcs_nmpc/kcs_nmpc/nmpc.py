"""NMPC path follower on the project's MMG model: real-time iteration, condensed QP (no rclpy).

Internal model: ``kcs_sim.model_casadi`` (the simulator's equations, rudder actuator with its
saturations included) in calm water, discretised exactly as the simulator steps it: N
intervals of ``step_nd`` [L/U_des], each ``substeps`` classic RK4 sub-steps with the rudder
command held (the runner's ``step_nd(..., dt_nd=0.3, substeps=3)``). The disturbance (wind,
current, propeller revolutions) is not part of the ``Controller`` protocol, so the internal
model starts as calm water at the design revolutions; with ``estimate_disturbance`` (the
default) it learns two of them from its own one-step prediction errors (offset-free MPC,
Pannocchia and Rawlings 2003, in its simplest form):

    drift  d <- d + a ((p_meas - p_pred) / dt - d)                      [U_des, NED]
    revs   n <- n + a (u_meas - u_pred) / (du_pred / dn),  clipped to [0.3, 1.2] n_design

with a = dt / ``estimator_time_constant_nd``, p_pred and u_pred the model's step from the
last decision's state and command (at revolutions n, no drift). A uniform current is exactly a
drift of the positions (the model is written in velocities through the water: the hull sees
calm water), so the prediction adds d t_k to every predicted position; n enters the model as
the propeller revolutions. Wind is not estimated: its force shows in u, v, r, which every
decision measures anew, and the estimates absorb what part of it they can.

Decision variables: the rudder commands U = (delta_c_0 .. delta_c_{N-1}) [rad]; the states
are eliminated (single shooting, condensed). Cost (per decision, t_k = k step_nd):

    J = h w_c sum_{k=1..N} e_k^2 + w_psi e_psi,N^2 + h w_d sum_k delta_c,k^2
        + (w_r / h) sum_k (delta_c,k - delta_c,k-1)^2

e_k the contour error of predicted position k (``kcs_nmpc.contour``: distance to the
polyline in an arclength window ahead of the ship, the corner unfolded for a prediction that
runs past a vertex; no lag term, the speed is not actuated), e_psi,N = ssa(psi_N - path
angle there) the heading error at the end of the horizon, delta_c,-1 the command now applied.
Constraints: |delta_c,k| <= rudder_limit_rad and |delta_c,k - delta_c,k-1| <=
rudder_rate_limit_nd h (the actuator's own rate cap by default).

Real-time iteration (Diehl, Bock and Schloeder 2005): per decision one Gauss-Newton SQP step
from the previous plan shifted by one interval: simulate and linearise along the guess and
condense the sensitivities (one compiled CasADi call), project the predicted positions onto
the path, solve the dense N x N QP (DAQP by default), take the full step. A failed or
non-finite solve takes a fallback (the shifted previous plan, else the PD-ILOS command),
counted in ``solve_failures`` and ``fallback_count``, never silent.
"""

import functools
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import casadi as ca
import numpy as np

from kcs_common.angles import ssa
from kcs_common.state import DELTA, PSI, STATE_SIZE, U, V, X, Y, check_state_nd
from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_guidance.progress import end_reached
from kcs_guidance.waypoints import (DEFAULT_FINAL_RADIUS_L, DEFAULT_SWITCH_RADIUS_L,
                                    WaypointManager, path_geometry, course_over_ground_rad)
from kcs_nmpc.codegen import compiled_function
from kcs_nmpc.contour import ContourPath
from kcs_sim.constants import PROP_REV_S, RUDDER_LIMIT_RAD, RUDDER_RATE_MAX_ND
from kcs_sim.model import MAX_SUBSTEP_ND
from kcs_sim.model_casadi import rk4_expr

QP_SOLVERS = {"daqp": {}, "qpoases": {"printLevel": "none", "sparse": False},
              "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                                "max_iter": 20000, "polish": True}}}


@dataclass(frozen=True)
class NMPCConfig:
    """NMPC parameters (ours). The weights were chosen on the paper's ellipse and eight, the
    validation paths of ``training`` (those of ``ddpg_paper.yaml``, turns up to 60 deg, and of
    ``sac_preview.yaml``, turns up to 150 deg) and hand-made corners, never the held-out suite:
    ``rudder_weight`` 1.0 gave the lowest mean RMS error on the sharp-turn validation paths
    (0.28 L, 7 of 8 completed under the benchmark's v2 rule) at less mean |rudder| than
    ``pd_tuned`` on both validation sets.

    Horizon: ``horizon_steps`` N intervals of ``step_nd`` [L/U_des] (40 x 0.3 = 12, about
    12 L of path at u' = 1: more than the 8.5 L wheel-over distance R tan(80 deg) of a 160 deg
    corner at R = 1.5 L), ``substeps`` RK4 sub-steps per interval. Weights: ``contour_weight``
    w_c [1/(L^2 L/U_des)], ``terminal_heading_weight`` w_psi [1/rad^2], ``rudder_weight`` w_d
    [1/(rad^2 L/U_des)], ``rudder_rate_weight`` w_r [1/((rad U_des/L)^2 L/U_des)]. Limits:
    ``rudder_limit_rad``, ``rudder_rate_limit_nd`` [rad per L/U_des] (the actuator's 5 deg/s).
    Solver: ``qp_solver`` (a key of QP_SOLVERS), ``sqp_iterations`` per decision (1: RTI),
    ``cold_start_iterations`` at the first decision of a path, ``compiled`` (gcc-compiled
    CasADi code, else the virtual machine). Path: contour window ``back_L`` behind and
    ``preview_L`` ahead of the ship's progress [L], each stage's window ending
    ``progress_margin_L`` past the distance its prediction has sailed; ``switch_radius_L`` /
    ``final_radius_L`` the circles of acceptance of the waypoint manager that says when the path is finished
    (PD-ILOS's defaults; see ``NMPCController.finished``). Disturbance: ``estimate_disturbance``
    (the drift and revolutions of the module doc), ``estimator_time_constant_nd`` their filter's
    time constant [L/U_des]: of 3, 6 and 12, 3 gave the lowest mean RMS error over the
    ``sac_preview.yaml`` validation paths in calm, the scenario wind, ``calm_c10``,
    ``calm_slow``, ``bft6``, ``bft6_c10`` and ``bft8_c10`` (it halves the error in a 1 m/s
    current; in the scenario wind it is worse on 2 of the 8 paths, whose sharp corners
    branch on perturbations as small as 1e-3 U_des).
    """

    horizon_steps: int = 40
    step_nd: float = 0.3
    substeps: int = 3
    contour_weight: float = 1.0
    terminal_heading_weight: float = 3.0
    rudder_weight: float = 1.0
    rudder_rate_weight: float = 0.05
    rudder_limit_rad: float = RUDDER_LIMIT_RAD
    rudder_rate_limit_nd: float = RUDDER_RATE_MAX_ND
    qp_solver: str = "daqp"
    sqp_iterations: int = 1
    cold_start_iterations: int = 5
    compiled: bool = True
    back_L: float = 1.0
    preview_L: float = 24.0
    progress_margin_L: float = 1.5
    switch_radius_L: float = DEFAULT_SWITCH_RADIUS_L
    final_radius_L: float = DEFAULT_FINAL_RADIUS_L
    estimate_disturbance: bool = True
    estimator_time_constant_nd: float = 3.0

    def __post_init__(self) -> None:
        for name in ("horizon_steps", "substeps", "sqp_iterations", "cold_start_iterations"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("step_nd", "rudder_limit_rad", "rudder_rate_limit_nd", "preview_L",
                     "estimator_time_constant_nd"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name in ("contour_weight", "terminal_heading_weight", "rudder_weight",
                     "rudder_rate_weight", "back_L", "progress_margin_L"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if self.step_nd / self.substeps > MAX_SUBSTEP_ND:
            raise ValueError(f"step_nd / substeps = {self.step_nd / self.substeps:.4g} exceeds "
                             f"kcs_sim.model.MAX_SUBSTEP_ND = {MAX_SUBSTEP_ND} (RK4 on the "
                             "rudder lag); use more substeps")
        if self.qp_solver not in QP_SOLVERS:
            raise ValueError(f"qp_solver must be one of {tuple(QP_SOLVERS)}, got "
                             f"{self.qp_solver!r}")

    @property
    def horizon_nd(self) -> float:
        """Prediction horizon N step_nd [L/U_des]."""
        return self.horizon_steps * self.step_nd

    def to_dict(self) -> Dict[str, Any]:
        """Plain dict of the parameters (for logs and JSON)."""
        return asdict(self)


def linearisation_function(cfg: NMPCConfig) -> ca.Function:
    """``lin(x0 (7,), U (1, N), n_rps) -> (X (7, N), Sx, Sy, Spsi (N, N))``: the
    single-shooting rollout x_{k+1} = F(x_k, u_k; n) from x_0 = x0 at propeller revolutions
    n [rev/s], and the sensitivities of the predicted
    north, east positions and heading, row k = d(x_{k+1}) / dU, condensed in the same call
    by S_{k+1} = A_k S_k + B_k e_k^T (A_k = dF/dx, B_k = dF/du at (x_k, u_k)). Compiled
    with gcc when ``cfg.compiled``; built once per process for each horizon and step."""
    return _linearisation(cfg.horizon_steps, cfg.step_nd, cfg.substeps, cfg.compiled)


@functools.lru_cache(maxsize=8)
def _linearisation(n: int, step_nd: float, substeps: int, compiled: bool) -> ca.Function:
    x = ca.SX.sym("x", STATE_SIZE)
    u = ca.SX.sym("u")
    rps = ca.SX.sym("n_rps")
    x_next = rk4_expr(x, u, step_nd, substeps, propeller_rps=rps)
    step = ca.Function("kcs_nmpc_step", [x, u, rps], [x_next])
    stage = ca.Function("kcs_nmpc_stage", [x, u, rps],
                        [ca.jacobian(x_next, x), ca.jacobian(x_next, u)])
    x0 = ca.MX.sym("x0", STATE_SIZE)
    us = ca.MX.sym("U", 1, n)
    n_rps = ca.MX.sym("n_rps")
    xs = step.mapaccum("kcs_nmpc_rollout", n)(x0, us, ca.repmat(n_rps, 1, n))
    a, b = stage.map(n)(ca.horzcat(x0, xs[:, :-1]), us, ca.repmat(n_rps, 1, n))
    unit = ca.DM.eye(n)
    sens = ca.mtimes(b[:, 0], unit[0, :])
    rows = [sens[[X, Y, PSI], :]]
    for k in range(1, n):
        sens = ca.mtimes(a[:, STATE_SIZE * k:STATE_SIZE * (k + 1)], sens) \
            + ca.mtimes(b[:, k], unit[k, :])
        rows.append(sens[[X, Y, PSI], :])
    stacked = ca.vertcat(*rows)                               # (3N, N), rows x, y, psi
    lin = ca.Function(f"kcs_nmpc_lin_n{n}", [x0, us, n_rps],
                      [xs, stacked[0::3, :], stacked[1::3, :], stacked[2::3, :]],
                      ["x0", "U", "n_rps"], ["X", "Sx", "Sy", "Spsi"])
    return compiled_function(lin) if compiled else lin


@functools.lru_cache(maxsize=8)
def one_step_function(step_nd: float, substeps: int, compiled: bool) -> ca.Function:
    """``f(x (7,), u, n_rps) -> (x_next (7,), d x_next / d n_rps (7,))``: the model's step
    over ``step_nd`` (the estimator's prediction), compiled as the linearisation is."""
    x = ca.SX.sym("x", STATE_SIZE)
    u = ca.SX.sym("u")
    rps = ca.SX.sym("n_rps")
    x_next = rk4_expr(x, u, step_nd, substeps, propeller_rps=rps)
    fn = ca.Function("kcs_nmpc_one_step", [x, u, rps], [x_next, ca.jacobian(x_next, rps)])
    return compiled_function(fn) if compiled else fn


@dataclass
class DisturbanceEstimate:
    """The NMPC's estimate: ``drift_nd`` (north, east) [U_des] and ``propeller_rps`` [rev/s]
    (module doc); ``updates`` counts the steps that fed it."""

    drift_nd: np.ndarray = field(default_factory=lambda: np.zeros(2))
    propeller_rps: float = PROP_REV_S
    updates: int = 0


class DisturbanceEstimator:
    """The drift and revolutions filter of the module doc, fed by one step at a time."""

    #: one-step residuals smaller than this [L, U_des] are round-off, not a disturbance
    ROUND_OFF = 1e-9
    #: the revolutions are kept within these fractions of the design value
    RPS_RANGE = (0.3, 1.2)

    def __init__(self, cfg: NMPCConfig) -> None:
        self.cfg = cfg
        self.step = one_step_function(cfg.step_nd, cfg.substeps, cfg.compiled)
        self.estimate = DisturbanceEstimate()
        self._last: Optional[Tuple[np.ndarray, float]] = None

    def reset(self) -> None:
        """Forget the last step (a new path); the estimate itself is kept: the sea is."""
        self._last = None

    def observe(self, s: np.ndarray, held_command_rad: float) -> None:
        """Update from the state ``s`` reached from the last decision's state with the
        command ``held_command_rad`` held (module doc). Only a step of the model's own length
        is used (another hold time has no prediction)."""
        if self._last is None:
            return
        x_prev, dt_prev = self._last
        cmd = float(held_command_rad)
        self._last = None
        if abs(dt_prev - self.cfg.step_nd) > 1e-9:
            return
        est = self.estimate
        x_next, d_rps = (v.full().reshape(-1) for v in self.step(x_prev, cmd,
                                                                 est.propeller_rps))
        if not (np.isfinite(x_next).all() and np.isfinite(d_rps).all()):
            return
        gain = min(1.0, dt_prev / self.cfg.estimator_time_constant_nd)
        # below the two implementations' round-off (1e-15 apart) a residual is no disturbance
        res = np.where(np.abs(s - x_next) < self.ROUND_OFF, 0.0, s - x_next)
        drift = res[[X, Y]] / dt_prev
        est.drift_nd = est.drift_nd + gain * (drift - est.drift_nd)
        if abs(d_rps[U]) > 1e-6:
            lo, hi = (f * PROP_REV_S for f in self.RPS_RANGE)
            est.propeller_rps = float(np.clip(
                est.propeller_rps + gain * res[U] / d_rps[U], lo, hi))
        est.updates += 1

    def decided(self, s: np.ndarray, dt_nd: float) -> None:
        """Remember the state of a decision whose command is held for ``dt_nd``."""
        self._last = (np.array(s, dtype=float), float(dt_nd))


@dataclass
class QPData:
    """The condensed QP in the step dU: min 0.5 dU' H dU + g' dU, lbx <= dU <= ubx,
    lba <= D dU <= uba (D the difference matrix of the commands)."""

    h: np.ndarray
    g: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lba: np.ndarray
    uba: np.ndarray


def difference_matrix(n: int) -> np.ndarray:
    """D (n, n): (D U)_0 = U_0, (D U)_k = U_k - U_{k-1}."""
    return np.eye(n) - np.eye(n, k=-1)


def build_qp(cfg: NMPCConfig, u_plan: np.ndarray, previous_rad: float, e_L: np.ndarray,
             e_jac: np.ndarray, psi_err_rad: float, psi_jac: np.ndarray) -> QPData:
    """Gauss-Newton QP of the cost in the module doc at the plan ``u_plan`` (N,) [rad].

    ``e_L`` (N,) contour errors and ``e_jac`` (N, N) their Jacobian w.r.t. U; ``psi_err_rad``
    and ``psi_jac`` (N,) the terminal heading error and its gradient; ``previous_rad`` the
    command applied now (the rate constraint of the first interval).
    """
    n, h = cfg.horizon_steps, cfg.step_nd
    d = difference_matrix(n)
    du = d @ u_plan
    du[0] -= previous_rad
    wc, wt = h * cfg.contour_weight, cfg.terminal_heading_weight
    wd, wr = h * cfg.rudder_weight, cfg.rudder_rate_weight / h
    hess = 2.0 * (wc * e_jac.T @ e_jac + wt * np.outer(psi_jac, psi_jac)
                  + wd * np.eye(n) + wr * d.T @ d)
    grad = 2.0 * (wc * e_jac.T @ e_L + wt * psi_jac * psi_err_rad + wd * u_plan
                  + wr * d.T @ du)
    lim, rate = cfg.rudder_limit_rad, cfg.rudder_rate_limit_nd * h
    return QPData(h=hess, g=grad, lbx=-lim - u_plan, ubx=lim - u_plan, lba=-rate - du,
                  uba=rate - du)


class SolveError(RuntimeError):
    """One NMPC iteration could not produce a finite, solved plan."""


class RTISolver:
    """The optimiser: linearisation function, QP solver and one SQP iteration on a path."""

    def __init__(self, cfg: NMPCConfig) -> None:
        self.cfg = cfg
        self.lin = linearisation_function(cfg)
        n = cfg.horizon_steps
        d = difference_matrix(n)
        self._d = d
        opts = {"error_on_fail": False, **QP_SOLVERS[cfg.qp_solver]}
        self.qp = ca.conic("kcs_nmpc_qp", cfg.qp_solver,
                           {"h": ca.DM.ones(n, n).sparsity(), "a": ca.DM(d).sparsity()}, opts)
        self.last_prediction: Optional[np.ndarray] = None   #: X (7, N) of the last iteration

    def iterate(self, x0: np.ndarray, u_plan: np.ndarray, previous_rad: float,
                path: ContourPath, s_lo_L: float, s_hi_L: float,
                disturbance: Optional[DisturbanceEstimate] = None) -> np.ndarray:
        """One Gauss-Newton SQP step from ``u_plan`` (N,); the new plan (N,) or SolveError.
        ``disturbance``: the estimated drift (added to the predicted positions) and
        revolutions (of the model); None = calm water at the design revolutions."""
        dist = disturbance if disturbance is not None else DisturbanceEstimate()
        xs, sx, sy, spsi = (v.full() for v in self.lin(x0, u_plan, dist.propeller_rps))
        if not (np.isfinite(xs).all() and np.isfinite(sx).all() and np.isfinite(sy).all()
                and np.isfinite(spsi).all()):
            raise SolveError("the prediction left the model's domain (non-finite rollout)")
        t_k = self.cfg.step_nd * np.arange(1, self.cfg.horizon_steps + 1)
        xs[[X, Y]] += dist.drift_nd[:, None] * t_k[None, :]
        self.last_prediction = xs
        proj = path.project(xs[X:Y + 1].T, s_lo_L, self._stage_bounds(x0, xs, s_lo_L, s_hi_L))
        e_jac = proj.normal[:, :1] * sx + proj.normal[:, 1:] * sy
        # The terminal heading residual 2 sin(e/2) (its square is 2 (1 - cos e)): smooth
        # through e = 180 deg, where the wrapped error itself jumps sign and the Gauss-Newton
        # step would keep a ship turning the long way round (a loop) after a sharp corner.
        psi_err = float(ssa(xs[PSI, -1] - proj.path_angle_rad[-1]))
        qp = build_qp(self.cfg, u_plan, previous_rad, proj.error_L, e_jac,
                      2.0 * math.sin(0.5 * psi_err), math.cos(0.5 * psi_err) * spsi[-1])
        sol = self.qp(h=qp.h, g=qp.g, a=self._d, lbx=qp.lbx, ubx=qp.ubx, lba=qp.lba,
                      uba=qp.uba)
        stats = self.qp.stats()
        if not stats.get("success", False):
            raise SolveError(f"QP solver {self.cfg.qp_solver} failed: "
                             f"{stats.get('return_status', '?')}")
        step = np.asarray(sol["x"]).reshape(-1)
        if not np.isfinite(step).all():
            raise SolveError("QP solution not finite")
        return self._clip(u_plan + step, previous_rad)

    def _stage_bounds(self, x0: np.ndarray, xs: np.ndarray, s_lo_L: float, s_hi_L: float
                      ) -> np.ndarray:
        """Per stage, how far along the path its nearest point may lie [L]: the ship's
        progress plus the distance the prediction has sailed to that stage plus
        ``progress_margin_L``. A predicted position may then not be referred to a later leg
        that passes near it (a path that folds back), which would pull the plan across the
        fold and skip the legs between."""
        pts = np.column_stack((np.array([x0[X], x0[Y]]), xs[X:Y + 1])).T
        sailed = np.cumsum(np.hypot(*np.diff(pts, axis=0).T))
        s_ship = s_lo_L + self.cfg.back_L
        return np.minimum(s_hi_L, s_ship + sailed + self.cfg.progress_margin_L)

    def _clip(self, u: np.ndarray, previous_rad: float) -> np.ndarray:
        """Remove the QP's round-off beyond the limits (a few 1e-12 rad at most)."""
        lim, rate = self.cfg.rudder_limit_rad, self.cfg.rudder_rate_limit_nd * self.cfg.step_nd
        out = np.empty_like(u)
        prev = previous_rad
        for k, v in enumerate(u):
            prev = min(max(v, prev - rate, -lim), prev + rate, lim)
            out[k] = prev
        return out


def shift_plan(u_plan: np.ndarray, dt_nd: float, step_nd: float) -> np.ndarray:
    """The plan (N,) advanced by ``dt_nd`` [L/U_des] (intervals of ``step_nd``), its last
    command repeated at the end: the warm start of the next decision."""
    n = len(u_plan)
    idx = np.floor((np.arange(n) * step_nd + dt_nd) / step_nd + 1e-9).astype(int)
    return u_plan[np.minimum(idx, n - 1)]


@dataclass
class NMPCStats:
    """Counters and decision times of an NMPC controller (all paths since construction)."""

    decisions: int = 0
    solve_failures: int = 0
    fallback_count: int = 0
    fallback_sources: Dict[str, int] = field(default_factory=lambda: {"shifted_plan": 0,
                                                                      "pd_ilos": 0})
    decision_times_s: List[float] = field(default_factory=list)
    decision_cpu_s: List[float] = field(default_factory=list)

    def summary(self) -> Dict[str, Any]:
        """JSON-ready figures: counts and the median/p95/p99/max decision time [ms], wall
        clock and this thread's CPU time (the latter is not inflated by other load)."""
        out: Dict[str, Any] = {"decisions": self.decisions,
                               "solve_failures": self.solve_failures,
                               "fallback_count": self.fallback_count,
                               "fallback_sources": dict(self.fallback_sources)}
        for key, times in (("decision_ms", self.decision_times_s),
                           ("decision_cpu_ms", self.decision_cpu_s)):
            t_ms = np.asarray(times) * 1e3
            for label, q in (("median", 50), ("p95", 95), ("p99", 99), ("max", 100)):
                out[f"{key}_{label}"] = float(np.percentile(t_ms, q)) if len(t_ms) else None
        return out


class NMPCController:
    """The NMPC path follower behind the ``kcs_guidance.controllers.Controller`` protocol.

    ``reset(waypoints_L, state_nd)`` sets the path start (the ship's position) -> waypoints;
    ``act(state_nd, dt_nd)`` returns the rudder command [rad]; ``finished`` is the waypoint
    manager's (PD-ILOS's rule and radii) or the end by progress (``end_reached``);
    ``disturbance`` its current estimate of the drift and revolutions. A PD-ILOS controller runs alongside on the same
    states (it is the last fallback, and needs its own integral state up to date).
    ``force_failures(n)`` makes the next n decisions fail as if the solver had (for tests).
    """

    name = "nmpc"

    def __init__(self, config: Optional[NMPCConfig] = None, **overrides: Any) -> None:
        cfg = config if config is not None else NMPCConfig()
        if overrides:
            cfg = NMPCConfig(**{**asdict(cfg), **overrides})
        self.config = cfg
        self.solver = RTISolver(cfg)
        self.waypoints = WaypointManager(cfg.switch_radius_L, cfg.final_radius_L)
        self.pd = PDILOSController(PDILOSConfig(switch_radius_L=cfg.switch_radius_L,
                                                final_radius_L=cfg.final_radius_L,
                                                rudder_limit_rad=cfg.rudder_limit_rad))
        self.stats = NMPCStats()
        self.estimator = DisturbanceEstimator(cfg) if cfg.estimate_disturbance else None
        self.last_reason = ""
        self._forced = 0
        self._path: Optional[ContourPath] = None
        self._plan = np.zeros(cfg.horizon_steps)
        self._plan_age = 0
        self._cold = True
        self._last_cmd = 0.0
        self.s_L = 0.0   #: the ship's progress along the path [L]
        self._progress_finished = False
        self.last_errors = None   #: the waypoint manager's PathErrors of the last act

    def reset(self, waypoints_L: np.ndarray, state_nd: np.ndarray) -> None:
        """New path from the ship's position in ``state_nd`` (7,); cold start of the plan."""
        s = check_state_nd(state_nd)
        start = np.array([s[X], s[Y]])
        self.waypoints.reset(waypoints_L, start)
        self.pd.reset(waypoints_L, s)
        vertices, _, _, _ = path_geometry(waypoints_L, start, self.config.switch_radius_L,
                                          self.config.final_radius_L)
        self._path = ContourPath(vertices, extension_L=self.config.preview_L
                                 + 2.0 * self.config.horizon_nd)
        self._plan = np.full(self.config.horizon_steps, float(s[DELTA]))
        self._plan_age = 0
        self._cold = True
        self._last_cmd = float(s[DELTA])
        self.s_L = 0.0
        self._progress_finished = False
        self.last_reason = ""
        if self.estimator is not None:
            self.estimator.reset()

    @property
    def disturbance(self) -> Optional[DisturbanceEstimate]:
        """The current disturbance estimate (None with ``estimate_disturbance`` off)."""
        return None if self.estimator is None else self.estimator.estimate

    @property
    def switch_radius_L(self) -> float:
        """Circle of acceptance of the intermediate waypoints [L] (the waypoint manager's)."""
        return self.config.switch_radius_L

    @property
    def final_radius_L(self) -> float:
        """Circle of acceptance of the last waypoint [L]."""
        return self.config.final_radius_L

    @property
    def finished(self) -> bool:
        """True once the last waypoint is reached: the waypoint manager's rule (PD-ILOS's),
        or the ship's nearest point on the path past the end of the last segment (its
        normal passed) or within ``final_radius_L`` of the last waypoint while on the last
        segment. The second form lets a corner cut wider than the circle of acceptance
        count as passed, as the progress along the path says it is."""
        return self.waypoints.finished or self._progress_finished

    def _update_progress(self, s: np.ndarray) -> None:
        """The ship's progress ``s_L`` (nearest point in the window) and the end test."""
        cfg = self.config
        proj = self._path.project(s[X:Y + 1].reshape(1, 2), self.s_L - cfg.back_L,
                                  self.s_L + cfg.preview_L)
        self.s_L = float(proj.s_L[0])
        path = self._path
        end = path.end_L
        if end_reached(self.s_L, path.length_L, path.last_segment_s_L,
                       math.hypot(s[X] - end[0], s[Y] - end[1]), cfg.final_radius_L):
            self._progress_finished = True

    def force_failures(self, n: int = 1) -> None:
        """Treat the next ``n`` decisions as solver failures (tests of the fallback)."""
        self._forced += int(n)

    def act(self, state_nd: np.ndarray, dt_nd: float,
            applied_command_rad: Optional[float] = None) -> float:
        """Rudder command [rad] for the ship state (7,), held for ``dt_nd`` [L/U_des].

        The command before this one (the first interval's rate constraint and rate cost, the
        fallbacks, PD-ILOS's anti-windup) is by default this controller's own last answer;
        ``applied_command_rad`` [rad], where the caller knows the command the ship actually
        got over the last step (another controller steered, or noise was added: the
        imitation's expert labels), instead."""
        if self._path is None:
            raise RuntimeError("NMPCController.act called before reset")
        t0, c0 = time.perf_counter(), time.thread_time()
        s = check_state_nd(state_nd)
        if applied_command_rad is not None:
            self._last_cmd = float(applied_command_rad)
        if self.estimator is not None:
            self.estimator.observe(s, self._last_cmd)
        self.last_errors = self.waypoints.update(
            float(s[X]), float(s[Y]), course_over_ground_rad(float(s[PSI]), float(s[U]),
                                                             float(s[V])))
        self._update_progress(s)
        pd_cmd = self.pd.act(s, dt_nd, applied_command_rad=self._last_cmd)
        cmd = self._decide(s, pd_cmd)
        if self.estimator is not None:
            self.estimator.decided(s, dt_nd)
        self._plan = shift_plan(self._plan, dt_nd, self.config.step_nd)
        self._last_cmd = cmd
        self.stats.decisions += 1
        self.stats.decision_times_s.append(time.perf_counter() - t0)
        self.stats.decision_cpu_s.append(time.thread_time() - c0)
        return cmd

    def _decide(self, s: np.ndarray, pd_cmd: float) -> float:
        """Solve from the warm start; on failure take and count the fallback."""
        cfg = self.config
        try:
            if self._forced > 0:
                self._forced -= 1
                raise SolveError("forced failure (force_failures)")
            plan = self._plan
            for _ in range(cfg.cold_start_iterations if self._cold else cfg.sqp_iterations):
                plan = self.solver.iterate(s, plan, self._last_cmd, self._path,
                                           self.s_L - cfg.back_L, self.s_L + cfg.preview_L,
                                           self.disturbance)
        except (SolveError, RuntimeError) as exc:
            return self._fallback(str(exc), pd_cmd)
        self._plan, self._plan_age, self._cold = plan, 0, False
        self.last_reason = ""
        return float(plan[0])

    def _fallback(self, reason: str, pd_cmd: float) -> float:
        """The shifted previous plan while it lasts, else PD-ILOS within the rudder limits."""
        st = self.stats
        st.solve_failures += 1
        st.fallback_count += 1
        usable = (not self._cold and self._plan_age < self.config.horizon_steps - 1
                  and np.isfinite(self._plan).all())
        if usable:
            source, cmd = "shifted_plan", float(self._plan[0])
            self._plan_age += 1
        else:
            source = "pd_ilos"
            rate = self.config.rudder_rate_limit_nd * self.config.step_nd
            lim = self.config.rudder_limit_rad
            cmd = min(max(pd_cmd, self._last_cmd - rate, -lim), self._last_cmd + rate, lim)
            self._plan = np.full(self.config.horizon_steps, cmd)
        st.fallback_sources[source] += 1
        self.last_reason = f"fallback {source}: {reason}"
        return cmd

    def report(self) -> Dict[str, Any]:
        """Counters, decision times and the configuration (JSON-ready)."""
        out = {**self.stats.summary(), "config": self.config.to_dict()}
        if self.estimator is not None:
            est = self.estimator.estimate
            out["disturbance_estimate"] = {"drift_nd": est.drift_nd.tolist(),
                                           "propeller_rps": est.propeller_rps,
                                           "updates": est.updates}
        return out
