"""Waypoint paths of the paper and scenario files (pure core, no rclpy).

Frame NED: x north, y east, heading clockwise from north; lengths in ship lengths L.

A path is the polyline ``start -> wp_1 -> ... -> wp_M`` where ``start`` is the ship's start
position and ``wp_1..wp_M`` the waypoints (M >= 1). The rule is "at least one waypoint; with
the start position at least two points", so a single-waypoint case (the paper's quadrant runs)
is a one-segment path. No segment may be shorter than ``MIN_SEGMENT_L`` (a zero-length segment
has no direction).

The paper's cases (Sec. 5.1, 5.2 of the seed paper) as generators:

* ``quadrant_waypoints(q)``: one waypoint at (+-10 L, +-10 L), quadrants numbered as in
  mathematics on (x_L, y_L): 1 = (+, +) north-east, 2 = (-, +) south-east,
  3 = (-, -) south-west, 4 = (+, -) north-west. Start at the origin, heading 0.
* ``ellipse_waypoints()``: semi-axes 14 L (north) and 10 L (east), start (14 L, 0) heading
  pi/2, so the ship runs clockwise seen from above (north up, east right).
* ``eight_waypoints()``: two 9 L circles through the origin, tangent to north there (centres
  (0, +9 L) and (0, -9 L)); start at the origin heading 0, first circle to starboard (east),
  second to port (west).

The paper's counts (15 ellipse points, 23 eight points) are read as point lists that begin at
the start position and close on it: 15 = start + 14 points (the 14th back at the start),
23 = start + 11 on the first circle (the 11th at the origin) + 11 on the second. The
generators return the points *after* the start (14 and 22 rows), because the start position
is the first vertex of the polyline already; a waypoint on the start would be a zero-length
segment.
"""

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator

from kcs_common.angles import ssa
from kcs_common.config_io import ConfigError, quote, read_yaml_file, validate
from kcs_sim.sea import SeaState, SeaStateError, parse_sea_state, sea_state
from kcs_common.share import share_file

QUADRANT_DISTANCE_L = 10.0       #: paper Sec. 5.1: waypoints at (+-10 L, +-10 L)
ELLIPSE_SEMI_AXIS_NORTH_L = 14.0  #: paper Sec. 5.2, semi-major axis (along x, north)
ELLIPSE_SEMI_AXIS_EAST_L = 10.0   #: paper Sec. 5.2, semi-minor axis (along y, east)
ELLIPSE_POINTS = 15              #: paper's count, the start point included (see module doc)
EIGHT_RADIUS_L = 9.0             #: paper Sec. 5.2
EIGHT_POINTS = 23                #: paper's count, the start point included (see module doc)
MIN_SEGMENT_L = 1e-3             #: shortest allowed segment [L] (0.23 m at full scale)
MAX_START_SPEED_ND = 2.0         #: plausibility bound for a scenario's start surge speed [-]
MAX_WIND_SPEED_MPS = 60.0        #: plausibility bound for a scenario's wind speed [m/s]
MAX_SCENARIO_BYTES = 1_000_000   #: largest scenario file read [bytes] (about 40,000 waypoints)

#: A finite float in a scenario file (an integer is taken as a float; a bool or text is not).
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

PathLike = Union[str, os.PathLike]


class PathError(ValueError):
    """A waypoint array that is not a valid path (shape, non-finite, zero-length segment)."""


class ScenarioError(ConfigError):
    """A scenario that cannot be used; the message names the file, the field and the problem."""


# --------------------------------------------------------------------------------------------
# Path validation and the paper's generators
# --------------------------------------------------------------------------------------------
def validate_waypoints(waypoints_L: Any, start_xy_L: Optional[Sequence[float]] = None,
                       min_segment_L: float = MIN_SEGMENT_L) -> np.ndarray:
    """Check a waypoint list and return it as a new float array (M, 2) [L, NED].

    Refuses (``PathError``): not convertible to shape (M, 2), M < 1, non-finite numbers, two
    consecutive waypoints closer than ``min_segment_L``, and, when ``start_xy_L`` is given, a
    first waypoint closer than that to the start. Reusable for path messages.
    """
    try:
        wp = np.array(waypoints_L, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PathError(f"waypoints are not numbers: {exc}") from None
    if wp.ndim == 1 and wp.size == 2:
        wp = wp.reshape(1, 2)
    if wp.ndim != 2 or wp.shape[1] != 2:
        raise PathError(f"waypoints must have shape (M, 2) [x_L, y_L], got {wp.shape}")
    if wp.shape[0] < 1:
        raise PathError("need at least one waypoint (the start position is the other end of "
                        "the first segment)")
    bad = ~np.isfinite(wp).all(axis=1)
    if bad.any():
        raise PathError(f"waypoint {int(np.argmax(bad)) + 1} is not finite: "
                        f"{wp[np.argmax(bad)].tolist()}")
    points = wp
    offset = 1
    if start_xy_L is not None:
        start = np.asarray(start_xy_L, dtype=float).reshape(2)
        if not np.isfinite(start).all():
            raise PathError(f"start position is not finite: {start.tolist()}")
        points = np.vstack((start, wp))
        offset = 0
    seg = segment_lengths_L(points)
    short = seg < min_segment_L
    if short.any():
        i = int(np.argmax(short))
        a = "the start position" if (offset == 0 and i == 0) else f"waypoint {i + offset}"
        raise PathError(f"zero-length segment: {a} and waypoint {i + offset + 1} are "
                        f"{seg[i]:.3g} L apart (minimum {min_segment_L:g} L)")
    return wp


def segment_lengths_L(polyline: np.ndarray) -> np.ndarray:
    """Lengths (N-1,) of the segments of a polyline (N, 2); in the polyline's unit (L)."""
    pts = np.asarray(polyline, dtype=float).reshape(-1, 2)
    return np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)


def path_length_L(polyline: np.ndarray) -> float:
    """Total length of a polyline (N, 2); in the polyline's unit (L)."""
    return float(np.sum(segment_lengths_L(polyline)))


def polyline_L(start_xy_L: Sequence[float], waypoints_L: np.ndarray) -> np.ndarray:
    """Vertices (M+1, 2) of the planned path start -> wp_1 -> ... -> wp_M [L]."""
    start = np.asarray(start_xy_L, dtype=float).reshape(1, 2)
    return np.vstack((start, np.asarray(waypoints_L, dtype=float).reshape(-1, 2)))


def quadrant_waypoints(quadrant: int, distance_L: float = QUADRANT_DISTANCE_L) -> np.ndarray:
    """Single waypoint (1, 2) [L] of paper Sec. 5.1 in quadrant 1..4 of the (x_L, y_L) plane.

    1 = (+d, +d) north-east, 2 = (-d, +d) south-east, 3 = (-d, -d) south-west,
    4 = (+d, -d) north-west; the ship starts at the origin with heading 0.
    """
    signs = {1: (1.0, 1.0), 2: (-1.0, 1.0), 3: (-1.0, -1.0), 4: (1.0, -1.0)}
    if isinstance(quadrant, bool) or quadrant not in signs:
        raise ValueError(f"quadrant must be 1, 2, 3 or 4, got {quadrant!r}")
    if not (math.isfinite(distance_L) and distance_L > 0.0):
        raise ValueError(f"distance_L must be finite and > 0, got {distance_L!r}")
    sx, sy = signs[quadrant]
    return np.array([[sx * distance_L, sy * distance_L]])


def ellipse_waypoints(semi_axis_north_L: float = ELLIPSE_SEMI_AXIS_NORTH_L,
                      semi_axis_east_L: float = ELLIPSE_SEMI_AXIS_EAST_L,
                      n_points: int = ELLIPSE_POINTS) -> np.ndarray:
    """Ellipse of paper Sec. 5.2 (case I): (n_points - 1, 2) waypoints [L].

    Points x = a cos(theta_k), y = b sin(theta_k), theta_k = 2 pi k / (n_points - 1),
    k = 1 .. n_points - 1; k = 0 is the start (a, 0) (heading pi/2) and k = n_points - 1
    closes the loop on it. With the defaults: 14 waypoints, the last one (14 L, 0).
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) \
            or n_points < 4:
        raise ValueError(f"n_points must be an integer >= 4, got {n_points!r}")
    for name, v in (("semi_axis_north_L", semi_axis_north_L),
                    ("semi_axis_east_L", semi_axis_east_L)):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    theta = 2.0 * np.pi * np.arange(1, n_points) / (n_points - 1)
    wp = np.column_stack((semi_axis_north_L * np.cos(theta), semi_axis_east_L * np.sin(theta)))
    return _clean_zeros(wp)


def eight_waypoints(radius_L: float = EIGHT_RADIUS_L, n_points: int = EIGHT_POINTS
                    ) -> np.ndarray:
    """Figure eight of paper Sec. 5.2 (case II): (n_points - 1, 2) waypoints [L].

    Two circles of radius R through the origin, both tangent to north there: first the
    starboard circle (centre (0, +R)), then the port circle (centre (0, -R)), each split into
    m = (n_points - 1) / 2 equal arcs and each ending at the origin. The start (origin,
    heading 0) is the paper's first point. With the defaults: 22 waypoints (11 + 11).
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) \
            or n_points < 7 or n_points % 2 == 0:
        raise ValueError(f"n_points must be an odd integer >= 7, got {n_points!r}")
    if not (math.isfinite(radius_L) and radius_L > 0.0):
        raise ValueError(f"radius_L must be finite and > 0, got {radius_L!r}")
    m = (n_points - 1) // 2
    step = 2.0 * np.pi * np.arange(1, m + 1) / m
    a1 = -0.5 * np.pi + step                     # starboard circle, angle grows clockwise
    a2 = 0.5 * np.pi - step                      # port circle, the other way round
    c1 = np.column_stack((radius_L * np.cos(a1), radius_L + radius_L * np.sin(a1)))
    c2 = np.column_stack((radius_L * np.cos(a2), -radius_L + radius_L * np.sin(a2)))
    return _clean_zeros(np.vstack((c1, c2)))


def _clean_zeros(wp: np.ndarray) -> np.ndarray:
    """Replace float dust (|v| < 1e-12 L) by exact zeros so closing points sit on the start."""
    wp[np.abs(wp) < 1e-12] = 0.0
    return wp


# --------------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Scenario:
    """A closed-loop case: path, start pose and speed, constant wind.

    Attributes: waypoints (M, 2) [L, NED]; start position [L], heading [rad, clockwise from
    north], surge speed [U_des]; wind speed [m/s, full scale] and the direction it comes FROM
    [deg, clockwise from north] (the runner converts with ``kcs_sim.model.wind_from_to_rad``).
    Construction checks the path (``validate_waypoints`` with the start, ``PathError``) and
    stores the waypoints as a read-only float array; the plausibility bounds on speeds are
    the file loader's.
    """

    name: str
    waypoints_L: np.ndarray
    start_x_L: float = 0.0
    start_y_L: float = 0.0
    start_psi_rad: float = 0.0
    start_u_nd: float = 1.0
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 0.0
    description: str = ""
    source: str = "<memory>"
    path_generator: Optional[str] = None
    sea: Optional[SeaState] = None      #: wind model, gusts, current, propeller (None: wind only)
    extra: Dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("start_x_L", "start_y_L", "start_psi_rad", "start_u_nd", "wind_speed_mps",
                     "wind_from_deg"):
            if not math.isfinite(getattr(self, name)):
                raise PathError(f"{name} must be finite, got {getattr(self, name)!r}")
        wp = validate_waypoints(self.waypoints_L, start_xy_L=(self.start_x_L, self.start_y_L))
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints_L", wp)

    @property
    def start_xy_L(self) -> np.ndarray:
        """Start position (2,) [L]."""
        return np.array([self.start_x_L, self.start_y_L])

    @property
    def polyline_L(self) -> np.ndarray:
        """Planned path vertices start -> wp_1 .. wp_M, shape (M+1, 2) [L]."""
        return polyline_L(self.start_xy_L, self.waypoints_L)

    @property
    def length_L(self) -> float:
        """Length of the planned path start -> wp_M [L]."""
        return path_length_L(self.polyline_L)

    @property
    def is_calm(self) -> bool:
        """True when there is no wind (and no current, and the design speed)."""
        return self.wind_speed_mps == 0.0 and (self.sea is None or self.sea.is_calm)


class _Strict(BaseModel):
    """Base of the scenario file's sections: unknown keys refused, no type coercion."""

    model_config = ConfigDict(extra="forbid", strict=True)


def _pair(point: Any) -> List[float]:
    """One waypoint ``[x_L, y_L]``: two finite numbers."""
    if not isinstance(point, list) or len(point) != 2:
        raise ValueError(f"must be a pair [x_L, y_L], got {quote(point)}")
    for v in point:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"must be a pair of numbers [x_L, y_L], got {quote(point)}")
        if not math.isfinite(v):
            raise ValueError(f"must be finite, got {quote(point)}")
    return [float(point[0]), float(point[1])]


def _nonempty_points(points: List[Any]) -> List[Any]:
    if len(points) < 1:
        raise ValueError("must be a list of at least one [x_L, y_L] pair")
    return points


class _StartSection(_Strict):
    x_L: FiniteFloat
    y_L: FiniteFloat
    psi_deg: FiniteFloat
    u_nd: FiniteFloat

    @field_validator("u_nd")
    @classmethod
    def _ahead(cls, v: float) -> float:
        if not 0.0 < v <= MAX_START_SPEED_ND:
            raise ValueError(f"must be in (0, {MAX_START_SPEED_ND:g}] (ahead), got {v!r}")
        return v


class _WindSection(_Strict):
    speed_mps: FiniteFloat
    from_deg: FiniteFloat
    model: Optional[str] = None              # the sea-state fields, validated by kcs_sim.sea
    gust: Optional[Dict[str, Any]] = None

    @field_validator("speed_mps")
    @classmethod
    def _plausible(cls, v: float) -> float:
        if not 0.0 <= v <= MAX_WIND_SPEED_MPS:
            raise ValueError(f"must be in [0, {MAX_WIND_SPEED_MPS:g}] m/s, got {v!r}")
        return v


class _ScenarioFile(_Strict):
    name: Optional[Annotated[str, Field(min_length=1)]] = None
    description: str = ""
    path: Dict[str, Any]
    start: _StartSection
    wind: Optional[_WindSection] = None
    current: Optional[Dict[str, Any]] = None
    propeller_rps: Optional[Any] = None
    sea_state: Optional[str] = None


def _scenario_sea(src: str, spec: _ScenarioFile, raw: Dict[str, Any]) -> Optional[SeaState]:
    """The scenario's sea (kcs_sim.sea): a named ``sea_state``, or the ``wind`` (with
    ``model`` / ``gust``), ``current`` and ``propeller_rps`` sections; None for a plain wind."""
    own = [k for k in ("current", "propeller_rps") if k in raw]
    wind = raw.get("wind") or {}
    if spec.sea_state is not None:
        if own or "wind" in raw:
            raise ScenarioError(src, "sea_state", "give either sea_state or wind / current / "
                                                  "propeller_rps, not both")
        try:
            return sea_state(spec.sea_state)
        except SeaStateError as exc:
            raise ScenarioError(src, "sea_state", exc.problem) from None
    if not own and "model" not in wind and "gust" not in wind:
        return None
    data = {k: raw[k] for k in own}
    if "wind" in raw:
        data["wind"] = dict(wind)
    try:
        return parse_sea_state(data, src)
    except SeaStateError as exc:
        raise ScenarioError(exc.source, exc.field, exc.problem) from None


class _WaypointList(_Strict):
    waypoints_L: Annotated[List[Annotated[Any, AfterValidator(_pair)]],
                           AfterValidator(_nonempty_points)]


class _QuadrantArgs(_Strict):
    generator: str
    quadrant: int
    distance_L: Optional[FiniteFloat] = None


class _EllipseArgs(_Strict):
    generator: str
    semi_axis_north_L: Optional[FiniteFloat] = None
    semi_axis_east_L: Optional[FiniteFloat] = None
    n_points: Optional[int] = None


class _EightArgs(_Strict):
    generator: str
    radius_L: Optional[FiniteFloat] = None
    n_points: Optional[int] = None


_GENERATORS = {  # name: (waypoint function, its arguments in the file)
    "quadrant": (quadrant_waypoints, _QuadrantArgs),
    "ellipse": (ellipse_waypoints, _EllipseArgs),
    "eight": (eight_waypoints, _EightArgs),
}


def _parse_path(src: str, raw: Dict[str, Any]) -> Tuple[np.ndarray, Optional[str], Dict[str, Any]]:
    """The ``path`` section: a waypoint list or a generator with its arguments."""
    has_gen, has_wp = "generator" in raw, "waypoints_L" in raw
    if has_gen == has_wp:
        raise ScenarioError(src, "path", "give exactly one of 'generator' or 'waypoints_L'")
    if has_wp:
        spec = _validate(_WaypointList, raw, src, "path")
        return np.array(spec.waypoints_L, dtype=float), None, {}
    gen = raw["generator"]
    if gen not in _GENERATORS:
        raise ScenarioError(src, "path.generator", f"unknown generator {quote(gen)} "
                                                   f"(known: {', '.join(_GENERATORS)})")
    func, args_model = _GENERATORS[gen]
    kwargs = _validate(args_model, raw, src, "path").model_dump(exclude_unset=True)
    kwargs.pop("generator")
    try:
        wp = func(**kwargs)
    except ValueError as exc:
        raise ScenarioError(src, "path", str(exc)) from None
    return wp, gen, kwargs


def _validate(model: Any, data: Any, source: str, prefix: str = "") -> Any:
    """``config_io.validate`` with its ``ConfigError`` raised as a ``ScenarioError``."""
    try:
        return validate(model, data, source, prefix)
    except ConfigError as exc:
        raise ScenarioError(exc.source, exc.field, exc.problem) from None


def scenario_from_dict(data: Any, source: str = "<dict>", default_name: str = "scenario"
                       ) -> Scenario:
    """Validate a parsed scenario mapping (the YAML layout) and build a ``Scenario``.

    Raises ``ScenarioError`` naming ``source``, the field and the problem for: unknown keys, a
    missing field, a wrong type, non-finite numbers, an implausible speed, fewer than one
    waypoint, or a zero-length segment (start -> wp_1 included).
    """
    spec = _validate(_ScenarioFile, data, source)
    wp, gen, gen_kwargs = _parse_path(source, spec.path)
    st = spec.start
    try:
        wp = validate_waypoints(wp, start_xy_L=(st.x_L, st.y_L))
    except PathError as exc:
        raise ScenarioError(source, "path.waypoints_L" if gen is None else "path",
                            str(exc)) from None
    wind = spec.wind or _WindSection(speed_mps=0.0, from_deg=0.0)
    sea = _scenario_sea(source, spec, data)
    if sea is not None:
        wind = sea.wind
    return Scenario(name=spec.name or default_name, waypoints_L=wp, start_x_L=st.x_L,
                    start_y_L=st.y_L, start_psi_rad=float(ssa(math.radians(st.psi_deg))),
                    start_u_nd=st.u_nd, wind_speed_mps=wind.speed_mps,
                    wind_from_deg=wind.from_deg, description=spec.description, source=source,
                    path_generator=gen, sea=sea,
                    extra={"generator_args": gen_kwargs})


def scenario_dirs() -> List[Path]:
    """Folders searched for ``<name>.yaml``: the source tree first, then the installed share."""
    dirs = []
    here = Path(__file__).resolve().parent.parent / "scenarios"
    if here.is_dir():
        dirs.append(here)
    share = share_file("kcs_guidance", "scenarios")
    if share is not None and share.is_dir() and share not in dirs:
        dirs.append(share)
    return dirs


def list_scenarios() -> List[str]:
    """Names of the scenario files found in ``scenario_dirs()`` (sorted, unique)."""
    return sorted({p.stem for d in scenario_dirs() for p in d.glob("*.yaml")})


def load_scenario(name_or_path: PathLike) -> Scenario:
    """Load and validate a scenario by name (``ellipse_calm``) or by file path.

    A string with a path separator or a ``.yaml``/``.yml`` suffix, or any ``os.PathLike``, is
    a file; otherwise the name is looked up in ``scenario_dirs()``.
    """
    text = os.fspath(name_or_path)
    is_path = (not isinstance(name_or_path, str) or os.sep in text or "/" in text
               or text.endswith((".yaml", ".yml")))
    if is_path:
        path = Path(text)
    else:
        dirs = scenario_dirs()
        found = [d / f"{text}.yaml" for d in dirs if (d / f"{text}.yaml").is_file()]
        if not found:
            raise ScenarioError(text, "name", "no such scenario in "
                                f"{[str(d) for d in dirs]} (known: {', '.join(list_scenarios())})")
        path = found[0]
    src = str(path)
    try:
        data = read_yaml_file(path, MAX_SCENARIO_BYTES)
    except ConfigError as exc:
        raise ScenarioError(exc.source, exc.field, exc.problem) from None
    return scenario_from_dict(data, source=src, default_name=path.stem)


def check_acceptance(scenario: "Scenario", switch_radius_L: float, final_radius_L: float,
                     controller: str = "a controller") -> None:
    """Refuse (ScenarioError naming the file) a scenario that a controller with these circles
    of acceptance [L] would refuse, with the reason it gives (``WaypointManager.reset``: a
    segment not longer than its waypoint's circle of acceptance)."""
    from kcs_guidance.waypoints import WaypointManager   # waypoints imports this module

    try:
        WaypointManager(switch_radius_L, final_radius_L).reset(
            scenario.waypoints_L, (scenario.start_x_L, scenario.start_y_L))
    except ValueError as exc:
        raise ScenarioError(scenario.source, "path",
                            f"{exc} ({controller} would refuse this path)") from None

