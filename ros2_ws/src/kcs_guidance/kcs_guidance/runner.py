"""In-process closed loop: model core + any controller + scenario -> trajectory + metrics.

No ROS graph. One step k (dt_nd = 0.3 by default, the paper's decision interval):

    delta_c_k = controller.act(state_k, dt_nd)
    state_{k+1} = kcs_sim.model.step_nd(state_k, delta_c_k, dt_nd, wind_speed_nd, wind_to_rad)

The episode ends (``EpisodeResult.termination``) at the first state for which
``controller.finished`` is true (checked before and after ``act``; a command computed on that
state is not applied): ``finished``; when ``max_time_nd`` passes: ``max_time``; when the model
leaves its domain (``ModelDomainError``, recorded, not raised): ``model_domain_error``; when
the controller returns None or a non-finite command (its ``last_reason`` is kept):
``invalid_command``.
Wind from the scenario: speed [m/s] / U_des, direction FROM [deg] converted with
``kcs_sim.model.wind_from_to_rad``. Any object with ``reset / act / finished`` (and a ``name``)
works, so the DDPG evaluation uses the same runner; a controller's waypoint progress is its own.

CLI (prints a table, or JSON with ``--json``)::

    python -m kcs_guidance.runner --scenario ellipse_calm ellipse_wind eight_calm eight_wind
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from kcs_guidance.controllers import CONTROL_PERIOD_ND, Controller, PDILOSController
from kcs_guidance.metrics import REACH_TOLERANCE_L, compute_metrics
from kcs_guidance.paths import Scenario, list_scenarios, load_scenario
from kcs_sim.constants import TIME_SCALE_S, U_DES_MPS
from kcs_sim.sea import SeaSampler, SeaState
from kcs_sim.model import (DELTA, PSI, STATE_SIZE, X, Y, ModelDomainError, initial_state,
                           step_nd, wind_from_to_rad)

FINISHED = "finished"
MAX_TIME = "max_time"
MODEL_DOMAIN_ERROR = "model_domain_error"
INVALID_COMMAND = "invalid_command"


@dataclass
class EpisodeResult:
    """One closed-loop run. Arrays: N steps, N + 1 states.

    ``time_nd`` (N+1,) [L/U_des]; ``states_nd`` (N+1, 7) (``kcs_sim.model`` layout, delta is
    the actual rudder angle); ``rudder_cmd_rad`` (N,) the command held over
    [time_nd[k], time_nd[k+1]); ``metrics`` from ``compute_metrics`` on the actual rudder.
    """

    scenario: str
    controller: str
    dt_nd: float
    time_nd: np.ndarray
    states_nd: np.ndarray
    rudder_cmd_rad: np.ndarray
    termination: str
    metrics: Dict[str, Any]
    waypoints_L: np.ndarray
    start_xy_L: np.ndarray
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 0.0
    message: str = ""
    wall_time_s: float = 0.0
    extra: Dict[str, Any] = field(default_factory=dict)

    @property
    def time_s(self) -> np.ndarray:
        """Sample times (N+1,) [s, full scale]."""
        return self.time_nd * TIME_SCALE_S

    @property
    def x_L(self) -> np.ndarray:
        """North positions (N+1,) [L]."""
        return self.states_nd[:, X]

    @property
    def y_L(self) -> np.ndarray:
        """East positions (N+1,) [L]."""
        return self.states_nd[:, Y]

    @property
    def psi_rad(self) -> np.ndarray:
        """Headings (N+1,) [rad], not wrapped."""
        return self.states_nd[:, PSI]

    @property
    def rudder_rad(self) -> np.ndarray:
        """Actual rudder angles (N+1,) [rad]."""
        return self.states_nd[:, DELTA]

    @property
    def finished(self) -> bool:
        """True when the controller reported finished."""
        return self.termination == FINISHED

    def summary(self) -> Dict[str, Any]:
        """JSON-ready dict: identification, termination and metrics (NaN as None)."""
        out = {"scenario": self.scenario, "controller": self.controller, "dt_nd": self.dt_nd,
               "termination": self.termination, "message": self.message,
               "steps": int(len(self.rudder_cmd_rad)), "wall_time_s": self.wall_time_s,
               "wind_speed_mps": self.wind_speed_mps, "wind_from_deg": self.wind_from_deg}
        out.update(self.metrics)
        out.update(self.extra)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in out.items()}


def default_max_time_nd(scenario: Scenario, start_u_nd: Optional[float] = None) -> float:
    """Time budget [L/U_des]: twice the planned path length at the start speed, plus 30."""
    u = scenario.start_u_nd if start_u_nd is None else start_u_nd
    return 2.0 * scenario.length_L / u + 30.0


def sea_inputs(scenario: Scenario, sea: Optional[SeaState] = None
               ) -> Callable[[float, float], Dict[str, Any]]:
    """``inputs(t_s, dt_s)``: the disturbance keywords of ``step_nd`` for a step, from ``sea``
    (else the scenario's sea, else its plain wind), as the simulator core computes them."""
    sea = scenario.sea if sea is None else sea
    if sea is not None:
        return SeaSampler(sea).inputs
    wind = {"wind_speed_nd": scenario.wind_speed_mps / U_DES_MPS,
            "wind_to_rad": float(wind_from_to_rad(math.radians(scenario.wind_from_deg)))}
    return lambda _t_s, _dt_s: wind


def _step_loop(controller: Controller, state: np.ndarray, n_max: int, dt_nd: float,
               substeps: int, inputs: Callable[[float, float], Dict[str, Any]]) -> tuple:
    """The closed loop of :func:`run_closed_loop`: (states (k+1, 7), commands (k,), k,
    termination, message)."""
    states = np.empty((n_max + 1, STATE_SIZE))
    cmds = np.empty(n_max)
    states[0] = state
    termination, message, k, t_nd = MAX_TIME, "", 0, 0.0
    while k < n_max:
        if controller.finished:
            termination = FINISHED
            break
        command = controller.act(state.copy(), dt_nd)
        if controller.finished:
            termination = FINISHED
            break
        delta_c = math.nan if command is None else float(command)
        if not math.isfinite(delta_c):
            termination = INVALID_COMMAND
            message = (f"controller returned {command!r} at step {k}: "
                       f"{getattr(controller, 'last_reason', '')}").rstrip(": ")
            break
        try:
            state = step_nd(state, delta_c, dt_nd, substeps=substeps,
                            **inputs(t_nd * TIME_SCALE_S, dt_nd * TIME_SCALE_S))
        except ModelDomainError as exc:
            termination, message = MODEL_DOMAIN_ERROR, str(exc)
            break
        t_nd += dt_nd   # accumulated as the simulator core does (the same gust times)
        cmds[k] = delta_c
        k += 1
        states[k] = state
    else:
        if controller.finished:
            termination = FINISHED
    return states[:k + 1], cmds[:k], k, termination, message


def run_closed_loop(scenario: Union[Scenario, str, os.PathLike], controller: Controller,
                    dt_nd: float = CONTROL_PERIOD_ND, max_time_nd: Optional[float] = None,
                    substeps: int = 3, reach_tolerance_L: float = REACH_TOLERANCE_L,
                    sea: Optional[SeaState] = None) -> EpisodeResult:
    """Run ``controller`` on ``scenario`` (object, name or file) and return the episode.

    ``dt_nd``: control period and model step [L/U_des]; ``max_time_nd``: time limit (default
    ``default_max_time_nd``); ``substeps``: RK4 sub-steps per model step;
    ``reach_tolerance_L``: passed to ``compute_metrics``; ``sea``: a sea state replacing the
    scenario's (at other propeller revolutions the ship starts at their steady speed).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if not (math.isfinite(dt_nd) and dt_nd > 0.0):
        raise ValueError(f"dt_nd must be finite and > 0, got {dt_nd!r}")
    the_sea = sc.sea if sea is None else sea
    u0 = sc.start_u_nd if the_sea is None else the_sea.start_u_nd(sc.start_u_nd)
    t_max = default_max_time_nd(sc, u0) if max_time_nd is None else float(max_time_nd)
    if not (math.isfinite(t_max) and t_max > 0.0):
        raise ValueError(f"max_time_nd must be finite and > 0, got {max_time_nd!r}")
    n_max = int(math.ceil(t_max / dt_nd - 1e-9))

    state = initial_state(u_nd=u0, x_L=sc.start_x_L, y_L=sc.start_y_L,
                          psi_rad=sc.start_psi_rad)
    t0 = time.perf_counter()
    controller.reset(sc.waypoints_L, state.copy())
    states, cmds, k, termination, message = _step_loop(controller, state, n_max, dt_nd,
                                                       substeps, sea_inputs(sc, sea))
    wall = time.perf_counter() - t0

    time_nd = dt_nd * np.arange(k + 1)
    if k >= 1:
        metrics = compute_metrics(time_nd * TIME_SCALE_S, states[:, X], states[:, Y],
                                  states[:, DELTA], sc.waypoints_L, start_xy_L=sc.start_xy_L,
                                  reach_tolerance_L=reach_tolerance_L)
    else:
        metrics = {}
    return EpisodeResult(scenario=sc.name, controller=str(getattr(controller, "name", "?")),
                         dt_nd=float(dt_nd), time_nd=time_nd, states_nd=states,
                         rudder_cmd_rad=cmds, termination=termination, metrics=metrics,
                         waypoints_L=np.array(sc.waypoints_L), start_xy_L=sc.start_xy_L,
                         wind_speed_mps=sc.wind_speed_mps, wind_from_deg=sc.wind_from_deg,
                         message=message, wall_time_s=wall,
                         extra={} if the_sea is None else {"sea_state": the_sea.name})


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
_TABLE_COLUMNS = (
    ("scenario", "{}"), ("termination", "{}"), ("rms_cte_L", "{:.3f}"), ("max_cte_L", "{:.3f}"),
    ("mean_abs_rudder_deg", "{:.2f}"), ("rudder_rate_rms_deg_s", "{:.3f}"),
    ("rudder_tv_deg", "{:.1f}"), ("time_s", "{:.0f}"), ("waypoints_reached", "{}"),
    ("n_waypoints", "{}"), ("wall_time_s", "{:.3f}"),
)


def _table(rows: List[Dict[str, Any]]) -> str:
    head = "| " + " | ".join(c for c, _ in _TABLE_COLUMNS) + " |"
    sep = "|" + "|".join("---" for _ in _TABLE_COLUMNS) + "|"
    lines = [head, sep]
    for r in rows:
        cells = [("-" if r.get(c) is None else fmt.format(r[c])) for c, fmt in _TABLE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run PD-ILOS on scenarios and print a markdown table or JSON (``--json``)."""
    ap = argparse.ArgumentParser(prog="python -m kcs_guidance.runner", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", nargs="+", default=None,
                    help="scenario names or YAML files (default: all known scenarios)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--list", action="store_true", help="list the known scenarios and exit")
    ap.add_argument("--dt-nd", type=float, default=CONTROL_PERIOD_ND,
                    help="control period [L/U_des] (default %(default)s)")
    ap.add_argument("--max-time-nd", type=float, default=None, help="time limit [L/U_des]")
    ap.add_argument("--switch-radius-L", type=float, default=None,
                    help="PD-ILOS circle of acceptance [L] (default: PDILOSConfig)")
    ap.add_argument("--kappa", type=float, default=None, help="ILOS integral gain [-]")
    args = ap.parse_args(argv)
    if args.list:
        print("\n".join(list_scenarios()))
        return 0
    overrides = {k: v for k, v in (("switch_radius_L", args.switch_radius_L),
                                   ("kappa", args.kappa)) if v is not None}
    step_nd(initial_state(), 0.0)            # compile / load the model kernel before timing
    rows = []
    for name in (args.scenario or list_scenarios()):
        ctrl = PDILOSController(**overrides)
        res = run_closed_loop(name, ctrl, dt_nd=args.dt_nd, max_time_nd=args.max_time_nd)
        row = res.summary()
        row["config"] = ctrl.config.to_dict()
        rows.append(row)
    if args.json:
        print(json.dumps(rows if len(rows) > 1 else rows[0], indent=2))
    else:
        print(_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
