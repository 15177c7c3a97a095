"""DDPG path-following controller: the trained actor behind the Controller protocol (no rclpy).

Same protocol as ``kcs_guidance.controllers.PDILOSController`` so that
``kcs_guidance.runner.run_closed_loop`` and the ROS agent node can drive it:

    ctrl = DDPGController.from_file()            # the shipped policy (or a path)
    ctrl.reset(waypoints_L, state_nd)            # new path from the ship state (7,)
    delta_c_rad = ctrl.act(state_nd, dt_nd)      # float, or None (see ctrl.last_reason)
    ctrl.finished                                # its WaypointManager reached the last point
    ctrl.last_errors                             # PathErrors of the last act (with chi_e)

Per ``act``: the WaypointManager switching rule and errors, the observation of
:func:`kcs_drl_agent.observation.observe` (the same function the training environment calls;
for a policy whose JSON gives the ``preview`` observation kind,
:func:`kcs_drl_agent.observation.observe_preview` on the controller's own path progress, the
function the batched environment calls with one row per ship),
the actor's tanh output times the action scale (35 deg). A state that is not finite gives no
command: ``act`` returns None and ``last_reason`` says why (never a NaN command).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch

from kcs_drl_agent.action import ActionSpec
from kcs_drl_agent.observation import (CALM, Disturbance, ObservationSpec, observe,
                                      observe_preview)
from kcs_drl_agent.policy import Actor, PolicyLoadError, load_policy
from kcs_guidance.progress import PathProgress
from kcs_guidance.waypoints import (DEFAULT_FINAL_RADIUS_L, PathErrors, WaypointManager,
                                    course_over_ground_rad)
from kcs_sim.model import PSI, STATE_SIZE, U, V, X, Y
from kcs_common.share import share_file
from kcs_common.state import check_state_nd

DEFAULT_POLICY_NAME = "ddpg_paper"
#: switching radius used when a policy's metadata does not give one [L]
DEFAULT_DDPG_SWITCH_RADIUS_L = 1.0
_MODELS_DIR = Path(__file__).resolve().parents[1] / "models"


def default_policy_path() -> Path:
    """The shipped policy's metadata file.

    Order: ``$KCS_DDPG_POLICY``; the source tree ``kcs_drl_agent/models/``; an installed
    ``share/kcs_drl_agent/models/`` (the ament index, ``kcs_common.share``).
    """
    env = os.environ.get("KCS_DDPG_POLICY")
    if env:
        return Path(env)
    src = _MODELS_DIR / f"{DEFAULT_POLICY_NAME}.json"
    if src.is_file():
        return src
    installed = share_file("kcs_drl_agent", "models", f"{DEFAULT_POLICY_NAME}.json")
    return installed if installed is not None else src


def _models_dir() -> Path:
    """The folder of the shipped policies: the source tree's, else the installed share's."""
    if _MODELS_DIR.is_dir():
        return _MODELS_DIR
    installed = share_file("kcs_drl_agent", "models")
    return installed if installed is not None else _MODELS_DIR


def shipped_policies() -> dict[str, Path]:
    """{name: metadata file} of the shipped policies: ``ddpg_paper``, ``sac_paper``, and
    those of ``models/groups/`` as ``groups/<name>`` (each a .json beside its .safetensors)."""
    base = _models_dir()
    found = {}
    for meta in sorted(base.glob("*.json")) + sorted(base.glob("groups/*.json")):
        if meta.with_suffix(".safetensors").is_file():
            found[meta.relative_to(base).with_suffix("").as_posix()] = meta
    return found


def resolve_policy(model: str) -> Path:
    """The metadata file that ``model`` names: empty = the default policy; a shipped name
    (``sac_paper``, ``groups/ddpg_paper_s1``) = that policy; else a file path. A path that
    does not exist raises :class:`PolicyLoadError` listing the shipped names."""
    model = model.strip()
    if not model:
        return default_policy_path()
    shipped = shipped_policies()
    if model in shipped:
        return shipped[model]
    path = Path(model).expanduser()
    if path.is_file() or path.with_suffix(".json").is_file():
        return path
    names = ", ".join(shipped) or "none found"
    raise PolicyLoadError(f"{model}: no such policy file, nor a shipped policy name "
                          f"(shipped: {names})")


def check_options(path: Path, spec: ObservationSpec, action: ActionSpec,
                  observation_names: Optional[tuple[str, ...]], action_mode: Optional[str]
                  ) -> None:
    """Refuse (PolicyLoadError naming both) a policy whose options differ from the agent's."""
    if observation_names is not None:
        want = tuple(observation_names)
        kind = "preview" if any(n.startswith("preview_") for n in want) else "paper"
        try:
            ObservationSpec(scale=(1.0,) * len(want), names=want, kind=kind)
        except ValueError as exc:
            raise PolicyLoadError(f"agent configuration: {exc}") from None
        if want != spec.names:
            raise PolicyLoadError(f"{path}: the policy's observation {list(spec.names)} does not "
                                  f"match the agent's configured observation {list(want)}")
    if action_mode is not None:
        try:
            ActionSpec(mode=action_mode)
        except ValueError as exc:
            raise PolicyLoadError(f"agent configuration: {exc}") from None
        if action_mode != action.mode:
            raise PolicyLoadError(f"{path}: the policy's action mode {action.mode!r} does not "
                                  f"match the agent's configured action mode {action_mode!r}")


class DDPGController:
    """Trained DDPG actor + WaypointManager; ``name = "ddpg"``.

    ``switch_radius_L``: circle of acceptance of the intermediate waypoints [L] (default the
    policy metadata's ``switch_radius_L``, else 1 L); ``final_radius_L``: of the last one
    (0.5 L, the paper's success region). ``action``: absolute (paper) or residual on PD-ILOS
    (:mod:`kcs_drl_agent.action`). ``disturbance``: the wind and current measured onboard
    (:class:`kcs_drl_agent.observation.Disturbance`, calm until set), read by the
    observation's disturbance components only.
    """

    name = "ddpg"

    def __init__(self, actor: Actor, spec: ObservationSpec, metadata: Optional[dict] = None,
                 switch_radius_L: Optional[float] = None,
                 final_radius_L: Optional[float] = None,
                 action: Optional[ActionSpec] = None):
        if actor.obs_size != spec.size:
            raise PolicyLoadError(f"actor takes {actor.obs_size} inputs but the observation "
                                  f"has {spec.size}")
        self.actor = actor.eval()
        self.spec = spec
        self.metadata = dict(metadata or {})
        ctrl_meta = self.metadata.get("controller", {})
        self.switch_radius_L = float(switch_radius_L if switch_radius_L is not None else
                                     ctrl_meta.get("switch_radius_L",
                                                   DEFAULT_DDPG_SWITCH_RADIUS_L))
        self.final_radius_L = float(final_radius_L if final_radius_L is not None else
                                    ctrl_meta.get("final_radius_L", DEFAULT_FINAL_RADIUS_L))
        self.action_scale_rad = float(actor.action_scale_rad.item())
        self.waypoints = WaypointManager(self.switch_radius_L, self.final_radius_L)
        self.action = action if action is not None else ActionSpec.from_dict(
            self.metadata.get("action"))
        self.base = self.action.base_controller()
        self.disturbance: Disturbance = CALM
        #: path progress of the preview observation (None for the paper's kind)
        self.progress = PathProgress(1, *spec.window_L) if spec.kind == "preview" else None
        #: the last command returned [rad] (the preview observation's last_command_rad)
        self.last_command_rad = 0.0
        self.last_reason = ""
        self.last_observation: Optional[np.ndarray] = None
        #: PathErrors of the last ``act`` (course_error_rad = chi_e of the observation), or None
        self.last_errors: Optional[PathErrors] = None
        self.source = ""
        self._progress_finished = False
        self._ready = False

    @classmethod
    def from_file(cls, path: Optional[str | os.PathLike] = None,
                  observation_names: Optional[tuple[str, ...]] = None,
                  action_mode: Optional[str] = None, **kwargs: Any) -> "DDPGController":
        """Load ``<stem>.safetensors`` + ``<stem>.json`` (default: the shipped policy).

        ``observation_names`` / ``action_mode``: the agent's configured options; a policy
        whose options differ is refused naming both (None = accept the policy's). Raises
        :class:`PolicyLoadError` naming the file and the problem.
        """
        p = default_policy_path() if path is None else Path(path)
        actor, meta = load_policy(p)
        try:
            spec = ObservationSpec.from_dict(meta["observation"])
        except (KeyError, TypeError, ValueError) as exc:
            raise PolicyLoadError(f"{p}: bad observation definition ({exc})") from exc
        try:
            action = ActionSpec.from_dict(meta.get("action"))
        except (TypeError, ValueError) as exc:
            raise PolicyLoadError(f"{p}: bad action definition ({exc})") from exc
        check_options(p, spec, action, observation_names, action_mode)
        ctrl = cls(actor, spec, meta, action=action, **kwargs)
        ctrl.source = str(p)
        return ctrl

    @property
    def finished(self) -> bool:
        """True once the last waypoint is reached: this controller's switching rule, or for
        the preview kind also the end by progress (``kcs_guidance.progress.end_reached``,
        the NMPC's and the training env's rule), so that a corner cut wider than a circle of
        acceptance does not leave the ship sailing on past the end."""
        return self._ready and (self.waypoints.finished or self._progress_finished)

    def reset(self, waypoints_L: np.ndarray, state_nd: np.ndarray) -> None:
        """New path from the ship's position in ``state_nd`` (7,)."""
        s = check_state_nd(state_nd)
        self.waypoints.reset(waypoints_L, (float(s[X]), float(s[Y])))
        if self.progress is not None:
            self.progress.reset_rows([0], [np.vstack((s[[X, Y]].reshape(1, 2),
                                                      self.waypoints.waypoints_L))])
        self.last_command_rad = 0.0
        self._progress_finished = False
        if self.base is not None:
            self.base.reset(waypoints_L, s)
        self.last_reason = ""
        self.last_observation = None
        self.last_errors = None
        self._ready = True

    @torch.no_grad()
    def act(self, state_nd: np.ndarray, dt_nd: float) -> Optional[float]:
        """Rudder command delta_c [rad] in [-35, 35] deg, or None with ``last_reason`` set.

        ``dt_nd`` is the hold time of the command; the policy was trained at the metadata's
        ``dt_nd`` (0.3) and is applied as is at other periods.
        """
        if not self._ready:
            raise RuntimeError("DDPGController.act called before reset")
        s = check_state_nd(state_nd)
        if not np.isfinite(s).all():
            bad = [i for i in range(STATE_SIZE) if not math.isfinite(s[i])]
            self.last_reason = f"non-finite state component(s) {bad}: no command"
            return None
        obs, err, chi_e = self._observe(s)
        self.last_observation = obs
        self.last_errors = dataclasses.replace(err, course_error_rad=float(chi_e))
        if not np.isfinite(obs).all():
            self.last_reason = f"non-finite observation {obs.tolist()}: no command"
            return None
        a = self.actor(torch.from_numpy(obs).reshape(1, -1))
        base = self.base.act(s, dt_nd) if self.base is not None else 0.0
        delta_c = self.action.rudder_rad(float(a.item()), base, self.action_scale_rad)
        if not math.isfinite(delta_c):
            self.last_reason = "policy output not finite: no command"
            return None
        self.last_reason = ""
        self.last_command_rad = delta_c
        return delta_c

    def _observe(self, s: np.ndarray) -> tuple[np.ndarray, PathErrors, float]:
        """(observation, the manager's errors, chi_e [rad]) of the state ``s`` for the kind."""
        if self.progress is None:
            return observe(self.waypoints, s, self.spec, self.disturbance)
        err = self.waypoints.update(float(s[X]), float(s[Y]))
        chi_e = self.waypoints.course_error_rad(
            course_over_ground_rad(float(s[PSI]), float(s[U]), float(s[V])), err.path_angle_rad)
        obs, _, _ = observe_preview(self.progress, s, self.spec, self.last_command_rad,
                                    self.disturbance)
        self._progress_finished |= bool(self.progress.end_reached(
            None, s[X], s[Y], self.waypoints.final_radius_L)[0])
        return obs, err, chi_e
