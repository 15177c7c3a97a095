"""The paper's waypoint-reaching MDP (section 4) over the KCS model; single and batched.

Episode (paper section 4.4): the ship starts at the origin, heading ``start_psi_rad`` (0),
u' = 1, v' = r' = 0, rudder 0; the destination is drawn 8 to 28 L away at a uniformly random
bearing. Each decision step holds the rudder command for dt = 0.3 (non-dimensional time),
advanced by ``kcs_sim.model.step_nd`` (fixed-step RK4).

Observation: :func:`kcs_drl_agent.observation.observe` (paper eq. 4, scaled), the one builder
shared with the agent; the geometry is ``kcs_guidance.waypoints.WaypointManager`` on the
one-segment path start -> goal.

Action: a in [-1, 1] (float32, shape (1,)), rudder command delta_c = a * 35 deg.

Reward (eq. 5-6), on the state after the step, d_c and d_wp in L, chi_e in rad:
    r1 = 2 exp(-d_c^2 / 12.5) - 1,  r2 = 1.3 exp(-10 |chi_e|) - 0.3,  r3 = -d_wp / 4,
    r_t = r1 + r2 + r3  [- rudder_angle_penalty a^2 - rudder_change_penalty (a - a_prev)^2
                         - cross_track_penalty |d_c|]
    + goal_reward (100) on entering goal_radius_L (0.5 L) of the goal.
The bracketed penalties are options (all 0 in the paper); a = delta_c / 35 deg.

Path reward (``reward_kind: path``; not in the paper), for the preview controllers: with s the
progress along the polyline and e the signed error to it (``kcs_guidance.progress``), on the
state after the step,
    r_t = progress_reward (s_t - s_{t-1}) / dt_nd - path_distance_penalty |e_t|
          - rudder_angle_penalty a^2 - rudder_change_penalty (a - a_prev)^2
          [- cross_track_penalty |d_c|]
(progress in L per non-dimensional time: about 1 at design speed along the path); no bonus
for reaching a waypoint or the end. The episode ends (true terminal) when the waypoint
manager finishes the last waypoint (its circle of acceptance or its normal) or the progress
reaches the end (``kcs_guidance.progress.end_reached``, the preview controller's and the
NMPC's rule; a success when within ``end_tolerance_L`` of the path), or the model leaves its
domain; it is truncated (bootstrapped, counted as ``missed``) when |e| exceeds
``off_path_limit_L`` (no escape from the penalties by leaving) or at the time limit.

Training paths: ``path_kind: paper`` (the random goal, then random segments) or ``mixed``
(corners and arcs, ``training.envs.training_paths``). Observation ``observation_kind:
preview``: the path ahead (``kcs_drl_agent.observation.observe_preview_batch``).

Termination (true terminal, no bootstrapping): goal reached; waypoint missed = the ship is
beyond the goal (along-track distance >= segment length, i.e. past the normal through the
goal) while its velocity points away from the goal (v . (goal - p) < 0); the model leaving
its domain (ModelDomainError; counted apart). Truncation (time limit, bootstrapped): 160
decision steps without either.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np

from kcs_drl_agent.action import ActionSpec
from kcs_drl_agent.observation import (OBSERVATION_NAMES, Disturbance, ObservationSpec,
                                      observe_batch, observe_preview_batch)
from kcs_guidance.progress import PathProgress
from kcs_guidance.waypoints import BatchedWaypointManager
from kcs_sim.constants import RUDDER_LIMIT_RAD
from kcs_sim.model import PSI, STATE_SIZE, U, V, X, Y, ModelDomainError, initial_state, step_nd
from training.envs.sea import ShipDisturbances, sea_config
from training.envs.training_paths import check_mixed, mixed_path

#: the paper's observation: a preview env takes only the waypoint manager's errors from it
_PAPER_SPEC = ObservationSpec()
#: episode end reasons (info["reason"])
RUNNING, GOAL, MISSED, TIME_LIMIT, MODEL_DOMAIN = "running", "goal", "missed", "time_limit", \
    "model_domain"


@dataclass
class EnvConfig:
    """MDP parameters; defaults are the paper's (section 4) unless marked."""

    dt_nd: float = 0.3                    # decision interval (non-dimensional time)
    substeps: int = 3                     # RK4 sub-steps per decision (ours)
    max_steps: int = 160                  # time limit (truncation)
    goal_radius_L: float = 0.5            # success region
    goal_reward: float = 100.0            # terminal bonus
    goal_distance_min_L: float = 8.0
    goal_distance_max_L: float = 28.0
    start_u_nd: float = 1.0
    start_psi_rad: float = 0.0            # goal bearing is random, so heading 0 loses nothing
    missed_waypoint: bool = True          # missed-waypoint termination
    observation_scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)   # paper: raw observation
    rudder_angle_penalty: float = 0.0     # option: w (delta_c / 35 deg)^2 per step
    rudder_change_penalty: float = 0.0    # option: w ((delta_c - delta_c_prev) / 35 deg)^2
    cross_track_penalty: float = 0.0      # option: w |d_c| (d_c in L) per step
    wind_speed_nd: float = 0.0            # training is in calm water (paper section 5.3)
    wind_to_rad: float = 0.0
    observation_names: tuple[str, ...] = OBSERVATION_NAMES   # + EXTRA_NAMES (rich variant)
    # multi-waypoint episodes (not in the paper; the rich variant): waypoint 1 as the paper's
    # goal, then episode_waypoints - 1 more, segments segment_min_L..segment_max_L long turning
    # up to +-max_turn_deg; intermediate waypoints switch at switch_radius_L (WaypointManager);
    # success and the missed-waypoint test apply to the last one.
    episode_waypoints: int = 1
    segment_min_L: float = 5.0
    segment_max_L: float = 10.0
    max_turn_deg: float = 60.0
    switch_radius_L: float = 2.0
    # r3 = -d / 4 with d the distance to the active waypoint (paper) or, "goal_along_path",
    # that plus the length of the path after it (no jump in r3 when a waypoint switches)
    distance_reward_to: str = "waypoint"
    # corners of varied sharpness (not in the paper): with min_turn_deg > 0 each turn of a
    # multi-waypoint episode is U(min_turn_deg, max_turn_deg) to a random side; 0 = U(-max, max)
    min_turn_deg: float = 0.0
    # action options (kcs_drl_agent.action): "absolute" (paper) or "residual" on PD-ILOS
    # (residual_pd_ilos: PDILOSConfig fields of the base, {} = paper) with the correction
    # bounded by residual_limit_deg; the rudder penalties price delta_c / 35 deg either way
    action_mode: str = "absolute"
    residual_limit_deg: float = 10.0
    residual_pd_ilos: dict = field(default_factory=dict)
    # disturbances (not in the paper): None = off = calm water, the paper's MDP; else
    # a mapping validated by training.envs.sea.SeaConfig (fixed sea state or randomised ranges)
    sea: Optional[dict] = None
    # the preview observation (kcs_drl_agent.observation, kind "preview"): the path ahead, with
    # its progress search window (back, ahead) [L] (kcs_guidance.progress)
    observation_kind: str = "paper"
    progress_window_L: tuple[float, float] = (1.0, 3.0)
    # the path reward (module doc): "paper" (eq. 5-6) or "path"
    reward_kind: str = "paper"
    progress_reward: float = 1.0
    path_distance_penalty: float = 1.0
    off_path_limit_L: float = 8.0
    end_tolerance_L: float = 1.0          # path reward: "success" = finished this close to it
    # training paths: "paper" or "mixed" (training.envs.training_paths: corners with turns
    # U(min_turn_deg, max_turn_deg) and legs segment_min_L..segment_max_L, and arcs)
    path_kind: str = "paper"
    first_leg_max_bearing_deg: float = 45.0
    arc_probability: float = 0.3
    arc_radius_L: tuple[float, float] = (11.0, 60.0)
    arc_turn_deg: tuple[float, float] = (45.0, 270.0)
    arc_chord_L: tuple[float, float] = (1.5, 4.0)

    def __post_init__(self) -> None:
        sea_config(self.sea)                 # validates the section (ConfigError names fields)
        self.observation_scale = tuple(float(s) for s in self.observation_scale)
        self.observation_names = tuple(self.observation_names)
        self.progress_window_L = tuple(float(w) for w in self.progress_window_L)
        try:
            self.observation_spec
        except ValueError as exc:
            raise ValueError(f"EnvConfig observation_names/observation_scale/observation_kind/"
                             f"progress_window_L: {exc}") from None
        self._check_path_options()
        if self.episode_waypoints < 1 or not (0 < self.segment_min_L <= self.segment_max_L):
            raise ValueError("EnvConfig: need episode_waypoints >= 1 and 0 < segment_min_L <= "
                             "segment_max_L")
        if self.episode_waypoints > 1 and self.segment_min_L <= self.switch_radius_L:
            raise ValueError("EnvConfig: segments must be longer than switch_radius_L")
        try:
            ActionSpec(mode=self.action_mode, residual_limit_deg=self.residual_limit_deg,
                       pd_ilos=self.residual_pd_ilos)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"EnvConfig action_mode/residual_limit_deg/residual_pd_ilos: "
                             f"{exc}") from None
        if not (0.0 <= self.min_turn_deg <= self.max_turn_deg):
            raise ValueError("EnvConfig: need 0 <= min_turn_deg <= max_turn_deg")
        if self.distance_reward_to not in ("waypoint", "goal_along_path"):
            raise ValueError("EnvConfig: distance_reward_to must be 'waypoint' or "
                             "'goal_along_path'")
        if not (0 < self.goal_distance_min_L <= self.goal_distance_max_L):
            raise ValueError("EnvConfig: need 0 < goal_distance_min_L <= goal_distance_max_L")
        if self.goal_distance_min_L <= self.goal_radius_L:
            raise ValueError("EnvConfig: goals must lie outside the goal radius")
        if self.max_steps < 1 or self.dt_nd <= 0 or self.goal_radius_L <= 0:
            raise ValueError("EnvConfig: max_steps, dt_nd and goal_radius_L must be positive")
        if min(self.rudder_angle_penalty, self.rudder_change_penalty,
               self.cross_track_penalty) < 0:
            raise ValueError("EnvConfig: reward penalties must be >= 0")

    def _check_path_options(self) -> None:
        """The reward and path-kind options (ValueError naming the field)."""
        if self.reward_kind not in ("paper", "path"):
            raise ValueError("reward_kind: must be 'paper' or 'path'")
        if self.path_kind not in ("paper", "mixed"):
            raise ValueError("path_kind: must be 'paper' or 'mixed'")
        for name in ("progress_reward", "path_distance_penalty"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name}: must be finite and >= 0")
        for name in ("off_path_limit_L", "end_tolerance_L"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name}: must be finite and > 0")
        if self.max_turn_deg > 180.0:
            raise ValueError("max_turn_deg: at most 180")
        if self.path_kind == "mixed":
            check_mixed(self)

    @property
    def observation_spec(self) -> ObservationSpec:
        if self.observation_kind == "preview":
            return ObservationSpec(scale=self.observation_scale, names=self.observation_names,
                                   kind="preview", window_L=self.progress_window_L)
        return ObservationSpec(scale=self.observation_scale, names=self.observation_names,
                               kind=self.observation_kind)

    @property
    def uses_progress(self) -> bool:
        """Whether the env tracks the path progress (preview observation or path reward)."""
        return self.observation_kind == "preview" or self.reward_kind == "path"

    @property
    def action_spec(self) -> ActionSpec:
        return ActionSpec(mode=self.action_mode, residual_limit_deg=self.residual_limit_deg,
                          pd_ilos=self.residual_pd_ilos)

    @property
    def disturbance(self) -> Disturbance:
        """What the observation's onboard disturbance components see (the episode's wind)."""
        return Disturbance(wind_speed_nd=self.wind_speed_nd, wind_to_rad=self.wind_to_rad)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["observation_scale"] = list(self.observation_scale)
        d["observation_names"] = list(self.observation_names)
        for k in ("progress_window_L", "arc_radius_L", "arc_turn_deg", "arc_chord_L"):
            d[k] = list(d[k])
        return d


def paper_reward(cross_track_error_L, course_error_rad, distance_to_waypoint_L):
    """r1 + r2 + r3 of eq. (5) (scalars or arrays); lengths in L, angle in rad."""
    r1 = 2.0 * np.exp(-np.square(cross_track_error_L) / 12.5) - 1.0
    r2 = 1.3 * np.exp(-10.0 * np.abs(course_error_rad)) - 0.3
    r3 = -np.asarray(distance_to_waypoint_L) / 4.0
    return r1 + r2 + r3


def random_turning_path(rng: np.random.Generator, start_xy_L: np.ndarray, heading_rad: float,
                        n_segments: int, segment_min_L: float, segment_max_L: float,
                        max_turn_deg: float, turn_first: bool = True,
                        min_turn_deg: float = 0.0) -> np.ndarray:
    """Waypoints (n_segments, 2) [L, NED] of a random polyline from ``start_xy_L``.

    Each segment turns by U(-max_turn_deg, max_turn_deg) from the previous heading (with
    ``min_turn_deg`` > 0: U(min_turn_deg, max_turn_deg) to a random side) (the first one too
    unless ``turn_first`` is False, then it keeps ``heading_rad``) and is
    U(segment_min_L, segment_max_L) long; draws in that order (turn, then length). The one
    generator of random multi-waypoint paths: the multi-waypoint MDP episodes here and the
    validation paths (training/evaluation/validation.py).
    """
    heading = float(heading_rad)
    p = np.asarray(start_xy_L, dtype=float).reshape(2)
    out = []
    for j in range(int(n_segments)):
        if (turn_first or j > 0) and min_turn_deg > 0:
            heading += math.radians(rng.uniform(min_turn_deg, max_turn_deg)
                                    * rng.choice((-1.0, 1.0)))
        elif turn_first or j > 0:
            heading += math.radians(rng.uniform(-max_turn_deg, max_turn_deg))
        length = rng.uniform(segment_min_L, segment_max_L)
        p = p + length * np.array([math.cos(heading), math.sin(heading)])
        out.append(p)
    return np.array(out).reshape(-1, 2)


class BatchedShipEnv:
    """N independent episodes stepped together with the batched model (step_nd on (N, 7)).

    ``step(actions)`` returns (next_obs, reward, terminated, truncated, info) for the
    transition just made; next_obs is the true next observation even where an episode ended.
    With ``autoreset`` the finished ships start new episodes at once, and ``self.obs`` is the
    observation to act on next (the reset one for those ships).

    ``group_seeds`` (K seeds): K independent groups of ``num_envs`` ships each (N = K
    num_envs), group g drawing its episodes from its own generator seeded ``group_seeds[g]``,
    so that group g sees exactly the episodes of ``BatchedShipEnv(cfg, num_envs,
    seed=group_seeds[g])`` (the K-seed trainer).

    Geometry and observation for all ships at once (``BatchedWaypointManager``,
    ``observe_batch``): the same switching rule and formulas as the agent's scalar path.
    """

    def __init__(self, cfg: EnvConfig, num_envs: int, seed: Optional[int] = None,
                 autoreset: bool = True, rng: Optional[np.random.Generator] = None,
                 group_seeds: Optional[Sequence[int]] = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.cfg = cfg
        if group_seeds is None:
            self.rngs = [rng if rng is not None else np.random.default_rng(seed)]
        else:
            self.rngs = [np.random.default_rng(int(s)) for s in group_seeds]
        self.group_size = int(num_envs)
        self.n = self.group_size * len(self.rngs)
        self.spec = cfg.observation_spec
        self.autoreset = autoreset
        self.manager = BatchedWaypointManager(self.n, cfg.switch_radius_L, cfg.goal_radius_L,
                                              max_waypoints=cfg.episode_waypoints)
        self.paths: list[np.ndarray] = [np.zeros((1, 2))] * self.n
        self.rest_L = np.zeros((self.n, cfg.episode_waypoints))   # path length after wp k
        self.states = np.zeros((self.n, STATE_SIZE))
        self.goals = np.zeros((self.n, 2))
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.prev_action = np.zeros(self.n)
        self.episode_return = np.zeros(self.n)
        self.obs = np.zeros((self.n, self.spec.size), dtype=np.float32)
        self.disturbances = ShipDisturbances(sea_config(cfg.sea), self.n, cfg.dt_nd)
        self.d_wp = np.zeros(self.n)
        self.chi_e = np.zeros(self.n)
        self.action_spec = cfg.action_spec
        self.bases = [self.action_spec.base_controller() for _ in range(self.n)]
        self.progress = (PathProgress(self.n, *cfg.progress_window_L,
                                      max_vertices=cfg.episode_waypoints + 1)
                         if cfg.uses_progress else None)
        self.path_s = np.zeros(self.n)            # progress along the path [L]
        self.path_e = np.zeros(self.n)            # signed error to the polyline [L]
        self.last_command_rad = np.zeros(self.n)  # the command held over the last step

    def rudder_rad(self, a: np.ndarray) -> np.ndarray:
        """Hook: rudder commands (N,) [rad] from normalised actions (N,), the agent's
        ``ActionSpec`` (residual mode: each ship's PD-ILOS on its current state)."""
        if not self.action_spec.residual:
            return a * RUDDER_LIMIT_RAD
        base = np.array([b.act(self.states[i], self.cfg.dt_nd) for i, b in enumerate(self.bases)])
        return self.action_spec.rudder_rad(a, base)

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the first (for a plain env: the only) group."""
        return self.rngs[0]

    # -- episodes --------------------------------------------------------------------------
    def sample_goal(self, group: int = 0) -> np.ndarray:
        """Goal (2,) [L]: distance U(min, max), bearing U(-pi, pi), from the origin."""
        c = self.cfg
        rng = self.rngs[group]
        dist = rng.uniform(c.goal_distance_min_L, c.goal_distance_max_L)
        bearing = rng.uniform(-math.pi, math.pi)
        return np.array([dist * math.cos(bearing), dist * math.sin(bearing)])

    def sample_path(self, group: int = 0) -> np.ndarray:
        """Waypoints (M, 2) [L]: the paper's random goal, then M - 1 random further segments."""
        c = self.cfg
        goal = self.sample_goal(group)
        rest = random_turning_path(self.rngs[group], goal, math.atan2(goal[1], goal[0]),
                                   c.episode_waypoints - 1, c.segment_min_L, c.segment_max_L,
                                   c.max_turn_deg, min_turn_deg=c.min_turn_deg)
        return np.vstack((goal.reshape(1, 2), rest))

    def reset_ship(self, i: int, goal_xy_L: Optional[np.ndarray] = None) -> None:
        """New episode for ship i; ``goal_xy_L`` (2,) or a path (M, 2) fixes the waypoints."""
        if goal_xy_L is None:
            self.reset_ships(np.array([i]))
            return
        path = np.asarray(goal_xy_L, float).reshape(-1, 2)
        self._start_episodes(np.array([i]), path[None], np.array([self._start_speed(i)]))
        self._observe_rows(np.array([i]))

    def reset_ships(self, rows: np.ndarray) -> None:
        """New random episodes for ships ``rows``, drawn in that order (so each group's
        generator is used as by ``reset_ship`` one ship at a time), set up and observed in one
        batch (per ship, only the draws: about 10 us, against 80 us for a ship's whole set-up)."""
        rows = np.asarray(rows, dtype=np.int64)
        if not len(rows):
            return
        c = self.cfg
        paths = np.empty((len(rows), c.episode_waypoints, 2))
        u0 = np.empty(len(rows))
        for j, i in enumerate(rows.tolist()):
            g = i // self.group_size
            if c.path_kind == "mixed":
                paths[j] = mixed_path(self.rngs[g], c)
            else:
                paths[j] = self.sample_path(g) if c.episode_waypoints > 1 else \
                    self.sample_goal(g)
            u0[j] = self._start_speed(i)
        self._start_episodes(rows, paths, u0)
        self._observe_rows(rows)

    def _start_speed(self, i: int) -> float:
        """Ship i's start speed u' [U_des] (a new episode of its sea, when it sails one)."""
        return self.disturbances.reset_ship(i) if self.disturbances.on else self.cfg.start_u_nd

    def _start_episodes(self, rows: np.ndarray, paths: np.ndarray, u0_nd: np.ndarray) -> None:
        """Episodes of the ships ``rows`` (R,) on paths (R, M, 2) [L] from start speeds
        (R,) [U_des], without the observation."""
        self._set_paths(rows, paths)         # first: a path it refuses changes nothing
        self.states[rows] = initial_state(u_nd=0.0, psi_rad=self.cfg.start_psi_rad)
        self.states[rows, U] = u0_nd
        self.steps[rows] = 0
        self.prev_action[rows] = 0.0
        self.last_command_rad[rows] = 0.0
        self.episode_return[rows] = 0.0
        for i in rows.tolist():
            if self.bases[i] is not None:
                self.bases[i].reset(self.paths[i], self.states[i])

    def _set_paths(self, rows: np.ndarray, paths: np.ndarray) -> None:
        """Paths (R, M, 2) [L] of the ships ``rows``: goal, path length after each waypoint
        (``rest_L``) and the waypoint manager (checked there: ``path_geometry_batch``)."""
        r, m = paths.shape[:2]
        self.manager.reset_rows(rows, paths, np.zeros((r, 2)))
        if self.progress is not None:
            self.progress.reset_rows(rows, [np.vstack((np.zeros((1, 2)), p)) for p in paths])
        for j, i in enumerate(rows.tolist()):
            self.paths[i] = paths[j]
        self.goals[rows] = paths[:, -1]
        if m > self.rest_L.shape[1]:
            self.rest_L = np.pad(self.rest_L, ((0, 0), (0, m - self.rest_L.shape[1])))
        self.rest_L[rows] = 0.0
        if m > 1:                            # the length after waypoint k: a reversed cumsum
            d = paths[:, 1:] - paths[:, :-1]
            seg = np.hypot(d[..., 0], d[..., 1])                              # (R, M - 1)
            self.rest_L[rows, :m - 1] = np.cumsum(seg[:, ::-1], axis=1)[:, ::-1]

    def _observe_rows(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Hook: observation of ships ``rows`` into ``self.obs`` (switching applied) from the
        agent's observation function with the config's options (``observe_batch``, the
        episode's disturbance, per ship when each sails its own sea); returns the path errors."""
        dist = ([self.disturbances.disturbance(int(i)) for i in rows] if self.disturbances.on
                else self.cfg.disturbance)
        preview = self.spec.kind == "preview"      # the manager for its errors and end only
        obs, err, chi_e = observe_batch(self.manager, self.states[rows],
                                        _PAPER_SPEC if preview else self.spec, rows, dist)
        if preview:
            obs, self.path_s[rows], self.path_e[rows] = observe_preview_batch(
                self.progress, self.states[rows], self.spec, self.last_command_rad[rows], rows,
                dist)
        elif self.progress is not None:
            self.path_s[rows], self.path_e[rows], _ = self.progress.update(
                rows, self.states[rows, X], self.states[rows, Y])
        self.obs[rows] = obs
        self.d_wp[rows] = err["distance_to_waypoint_L"]
        self.chi_e[rows] = chi_e
        return err

    def reset(self) -> np.ndarray:
        self.reset_ships(np.arange(self.n))
        return self.obs.copy()

    # -- dynamics ----------------------------------------------------------------------------
    def _advance(self, delta_c: np.ndarray) -> np.ndarray:
        """Step all ships; a ship leaving the model's domain keeps its state, flagged True."""
        c = self.cfg
        bad = np.zeros(self.n, dtype=bool)
        if self.disturbances.on:
            return self._advance_disturbed(delta_c, bad)
        try:
            self.states = step_nd(self.states, delta_c, c.dt_nd, c.wind_speed_nd, c.wind_to_rad,
                                  c.substeps)
        except ModelDomainError:
            for i in range(self.n):
                try:
                    self.states[i] = step_nd(self.states[i], float(delta_c[i]), c.dt_nd,
                                             c.wind_speed_nd, c.wind_to_rad, c.substeps)
                except ModelDomainError:
                    bad[i] = True
        return bad

    def _advance_disturbed(self, delta_c: np.ndarray, bad: np.ndarray) -> np.ndarray:
        """_advance in the sea of ``cfg.sea`` (training.envs.sea); the same fallback."""
        c = self.cfg
        kw = self.disturbances.step_inputs()
        try:
            self.states = step_nd(self.states, delta_c, c.dt_nd, substeps=c.substeps, **kw)
        except ModelDomainError:
            for i in range(self.n):
                try:
                    self.states[i] = step_nd(self.states[i], float(delta_c[i]), c.dt_nd,
                                             substeps=c.substeps,
                                             **self.disturbances.ship_inputs(i, kw))
                except ModelDomainError:
                    bad[i] = True
        return bad

    def _reward(self, a: np.ndarray, err: dict[str, np.ndarray], s_before: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (5-6) or the path reward (module doc) with the options, on the state after the
        step; (reward, success). ``a``: the rudder command / 35 deg (what the rudder penalties
        price); ``s_before``: the path progress before the step [L]."""
        c = self.cfg
        rows = np.arange(self.n)
        k = err["active_index"]
        d_c = err["cross_track_error_L"]
        d_wp = err["distance_to_waypoint_L"]
        if c.reward_kind == "path":
            reward = (c.progress_reward * (self.path_s - s_before) / c.dt_nd
                      - c.path_distance_penalty * np.abs(self.path_e))
        else:
            d_reward = d_wp + self.rest_L[rows, k] \
                if c.distance_reward_to == "goal_along_path" else d_wp
            reward = paper_reward(d_c, self.chi_e, d_reward)
        if c.rudder_angle_penalty > 0:
            reward -= c.rudder_angle_penalty * a * a
        if c.rudder_change_penalty > 0:
            reward -= c.rudder_change_penalty * (a - self.prev_action) ** 2
        if c.cross_track_penalty > 0:
            reward -= c.cross_track_penalty * np.abs(d_c)
        if c.reward_kind == "path":          # no bonus: the end is the manager's or by progress
            return reward, err["finished"] | self.progress.end_reached(
                rows, self.states[:, X], self.states[:, Y], c.goal_radius_L)
        on_last = k == self.manager.n_waypoints - 1
        success = on_last & (d_wp <= c.goal_radius_L)
        return reward + np.where(success, c.goal_reward, 0.0), success

    def _missed(self, err: dict[str, np.ndarray], success: np.ndarray) -> np.ndarray:
        """Missed waypoint: on the last segment, past the normal through the goal, moving away;
        with the path reward: off the path by more than ``off_path_limit_L``."""
        if self.cfg.reward_kind == "path":
            return ~success & (np.abs(self.path_e) > self.cfg.off_path_limit_L)
        if not self.cfg.missed_waypoint:
            return np.zeros(self.n, bool)
        s = self.states
        on_last = err["active_index"] == self.manager.n_waypoints - 1
        beyond = err["along_track_L"] >= err["segment_length_L"]
        vel_n = s[:, U] * np.cos(s[:, PSI]) - s[:, V] * np.sin(s[:, PSI])
        vel_e = s[:, U] * np.sin(s[:, PSI]) + s[:, V] * np.cos(s[:, PSI])
        moving_away = (vel_n * (self.goals[:, 0] - s[:, X])
                       + vel_e * (self.goals[:, 1] - s[:, Y])) < 0.0
        return ~success & on_last & beyond & moving_away

    def _ends(self, err: dict[str, np.ndarray], ended: np.ndarray, bad: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(success, missed, terminated, truncated) of the step; ``ended``: the goal reached
        (paper) or the path finished (path reward: a success when within ``end_tolerance_L``
        of it; off the path it is truncated, bootstrapped, not terminated)."""
        missed = self._missed(err, ended)
        over = self.steps >= self.cfg.max_steps
        if self.cfg.reward_kind == "path":
            terminated = ended | bad
            success = ended & (np.abs(self.path_e) <= self.cfg.end_tolerance_L)
            return success, missed, terminated, ~terminated & (over | missed)
        terminated = ended | missed | bad
        return ended, missed, terminated, ~terminated & over

    def step(self, actions: np.ndarray):
        """Apply normalised actions (N,) or (N, 1) in [-1, 1]; see the class docstring."""
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.n), -1.0, 1.0)
        delta_c = self.rudder_rad(a)
        if self.action_spec.residual:       # the penalties price the rudder, not the correction
            a = delta_c / RUDDER_LIMIT_RAD
        bad = self._advance(delta_c)
        self.steps += 1
        self.last_command_rad = np.asarray(delta_c, dtype=float).copy()
        s_before = self.path_s.copy()
        self.obs = np.empty_like(self.obs)     # a new array: the caller may hold the old one
        err = self._observe_rows(np.arange(self.n))
        next_obs = self.obs.copy()
        reward, ended = self._reward(a, err, s_before)
        success, missed, terminated, truncated = self._ends(err, ended, bad)
        self.prev_action = a
        self.episode_return += reward
        info = {"success": success, "missed": missed, "model_domain": bad,
                "episode_return": self.episode_return.copy(), "episode_length": self.steps.copy(),
                "rudder_command_rad": delta_c}
        if self.autoreset:
            self.reset_ships(np.flatnonzero(terminated | truncated))
        return next_obs, reward.astype(np.float32), terminated, truncated, info

    # -- checkpoint --------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue these episodes bit for bit (numpy arrays + RNGs)."""
        m = max(len(p) for p in self.paths)
        paths = np.full((self.n, m, 2), np.nan)
        for i, p in enumerate(self.paths):
            paths[i, :len(p)] = p
        return {"states": self.states.copy(), "goals": self.goals.copy(), "paths": paths,
                "steps": self.steps.copy(), "prev_action": self.prev_action.copy(),
                "episode_return": self.episode_return.copy(),
                "active_index": self.manager.active_index.copy(),
                "finished": self.manager.finished.copy(),
                "path_s": self.path_s.copy(), "last_command_rad": self.last_command_rad.copy(),
                "rngs": [r.bit_generator.state for r in self.rngs]}

    def load_state_dict(self, sd: dict[str, Any]) -> None:
        for r, state in zip(self.rngs, sd["rngs"]):
            r.bit_generator.state = state
        self.states = np.array(sd["states"], dtype=float)
        self.goals = np.array(sd["goals"], dtype=float)
        self.steps = np.array(sd["steps"], dtype=np.int64)
        self.prev_action = np.array(sd["prev_action"], dtype=float)
        self.episode_return = np.array(sd["episode_return"], dtype=float)
        paths = np.array(sd["paths"], dtype=float)
        for i in range(self.n):
            self._set_paths(np.array([i]), paths[i][np.isfinite(paths[i]).all(axis=1)][None])
        self.manager.active_index[:] = np.asarray(sd["active_index"], dtype=np.int64)
        self.manager.finished[:] = np.asarray(sd["finished"], dtype=bool)
        self.last_command_rad = np.array(sd.get("last_command_rad", np.zeros(self.n)), float)
        if self.progress is not None:
            self.progress.s_L[:] = np.asarray(sd["path_s"], dtype=float)
        self._observe_rows(np.arange(self.n))


class ShipWaypointEnv(gym.Env):
    """Gymnasium form of the MDP: one ship (a BatchedShipEnv of one, no autoreset).

    ``reset(options={"goal_xy_L": (x, y)})`` fixes the goal (or an (M, 2) path); otherwise
    it is drawn from the env's seeded generator (``reset(seed=...)``).
    """

    metadata = {"render_modes": []}

    def __init__(self, cfg: Optional[EnvConfig] = None):
        super().__init__()
        self.cfg = cfg if cfg is not None else EnvConfig()
        size = self.cfg.observation_spec.size
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._core: Optional[BatchedShipEnv] = None
        self._done = True

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if self._core is None or seed is not None:
            self._core = BatchedShipEnv(self.cfg, 1, autoreset=False, rng=self.np_random)
        goal = None if not options else options.get("goal_xy_L")
        self._core.reset_ship(0, goal)
        self._done = False
        return self._core.obs[0].copy(), self._info()

    def _info(self, step_info: Optional[dict] = None) -> dict[str, Any]:
        core = self._core
        info = {"goal_xy_L": core.goals[0].copy(), "state_nd": core.states[0].copy(),
                "distance_to_goal_L": float(core.d_wp[0])}
        if step_info is not None:
            for key in ("success", "missed", "model_domain"):
                info[key] = bool(step_info[key][0])
            info["rudder_command_rad"] = float(step_info["rudder_command_rad"][0])
        return info

    def step(self, action):
        if self._core is None or self._done:
            raise RuntimeError("step() called before reset() or after the episode ended")
        obs, rew, term, trunc, info = self._core.step(np.asarray(action, dtype=np.float64))
        self._done = bool(term[0] or trunc[0])
        return (obs[0].copy(), float(rew[0]), bool(term[0]), bool(trunc[0]), self._info(info))
