"""The live view's conversions: the graph's messages -> Foxglove messages (no rclpy).

Pure functions and one small state holder per ship, used by the thin `foxglove_bridge` node
and tested on their own. Everything drawn is in Foxglove's 3D convention, ENU (REP 103): the
frame `map` has x east, y north, z up; a ship's body frame `<ns>base_link` has x forward,
y to port, z up. Positions come from the NED ShipState through `kcs_common.messages.enu_pose`,
the same conversion as /kcs/odom, so the bridge's ship pose equals /kcs/odom.

What one ship gives (topics under the ship's namespace, `/kcs/viz/...`):
- `scene` (foxglove.SceneUpdate): the hull outline to scale (L 230 m, B 32.2 m), a heading
  arrow, the rudder (drawn 3x its chord so that it can be seen), the track sailed, the planned
  path with its waypoints and 0.5 L success circles, the active segment, the ILOS lookahead
  point (the point one lookahead distance down the active segment from the ship's
  along-track position), the wind arrow (pointing where the air goes, length 10 m per m/s),
  and a current arrow when a current is given;
- `pose` (foxglove.PoseInFrame, frame `map`), `tf` (foxglove.FrameTransforms map ->
  `<ns>base_link`);
- `series` (JSON): signed cross-track error [m] (positive: ship to starboard of the segment),
  heading error psi_d - psi [deg], rudder command and angle [deg], speed [m/s], for the Plot
  panel.
Every message carries the simulation time of the state it shows (the bridge logs it at that
time too), so Foxglove's timeline follows /clock.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Deque, Dict, List, Optional, Sequence, Tuple

import numpy as np

from foxglove.messages import (ArrowPrimitive, Color, FrameTransform, FrameTransforms,
                               LinePrimitive, LinePrimitiveLineType, Point3, Pose, PoseInFrame,
                               Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
                               TextPrimitive, Timestamp, Vector3)

from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_common.angles import ssa

#: Default ILOS lookahead distance [L] (paper Sec. 6.1; kcs_guidance.ilos.LOOKAHEAD_L).
LOOKAHEAD_L = 2.0
#: Success circle of the final waypoint [L] (kcs_guidance.waypoints.DEFAULT_FINAL_RADIUS_L).
REACH_RADIUS_L = 0.5
#: Points kept of the track sailed (one per state: 5.6 s of simulation each).
TRACK_POINTS = 5000
#: Drawing scales: wind arrow metres per m/s, current arrow metres per m/s, rudder exaggeration.
WIND_ARROW_M_PER_MPS = 10.0
CURRENT_ARROW_M_PER_MPS = 100.0
RUDDER_DRAW_SCALE = 3.0
RUDDER_CHORD_M = 0.035 * c.L_M   # about 8 m: the KCS rudder's chord, to scale before the 3x

SERIES_SCHEMA: Dict[str, Any] = {
    'type': 'object',
    'title': 'kcs.ShipSeries',
    'properties': {
        'time_s': {'type': 'number', 'description': 'simulation time [s]'},
        'step': {'type': 'integer'},
        'cross_track_error_m': {'type': 'number',
                                'description': 'signed, + = ship to starboard of the segment'},
        'cross_track_error_L': {'type': 'number'},
        'heading_error_deg': {'type': 'number', 'description': 'psi_d - psi, wrapped'},
        'rudder_command_deg': {'type': 'number'},
        'rudder_angle_deg': {'type': 'number'},
        'speed_mps': {'type': 'number'},
        'controller': {'type': 'string'},
    },
}

_GREY = Color(r=0.55, g=0.55, b=0.55, a=1.0)
_SHIP = Color(r=0.1, g=0.2, b=0.8, a=1.0)
_TRACK = Color(r=0.1, g=0.45, b=0.95, a=0.9)
_ACTIVE = Color(r=1.0, g=0.55, b=0.0, a=1.0)
_LOOK = Color(r=0.9, g=0.1, b=0.1, a=1.0)
_WIND = Color(r=0.2, g=0.65, b=0.3, a=1.0)
_CURRENT = Color(r=0.0, g=0.6, b=0.8, a=1.0)


def stamp(time_s: float) -> Timestamp:
    """Foxglove timestamp of ``time_s`` seconds of simulation time (>= 0)."""
    ns = int(round(max(time_s, 0.0) * 1e9))
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def time_ns(time_s: float) -> int:
    """Simulation time in integer nanoseconds (the log time of the bridge's messages)."""
    return int(round(max(time_s, 0.0) * 1e9))


def _yaw_quaternion(yaw_rad: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0))


def _pose(x: float, y: float, yaw_rad: float = 0.0, z: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw_quaternion(yaw_rad))


def _points(xy: np.ndarray, z: float = 0.0) -> List[Point3]:
    return [Point3(x=float(a), y=float(b), z=z) for a, b in np.asarray(xy).reshape(-1, 2)]


def ned_to_enu_xy(x_north_m, y_east_m) -> np.ndarray:
    """(N, 2) ENU points (east, north) [m] of NED coordinates [m]."""
    return np.column_stack([np.ravel(y_east_m), np.ravel(x_north_m)]).astype(float)


def _same_pose(a, b) -> bool:
    """True if two ShipStates hold the same position and heading (a re-offer)."""
    return (a.x_north_m, a.y_east_m, a.heading_rad) == (b.x_north_m, b.y_east_m, b.heading_rad)


@dataclass
class ShipView:
    """What the bridge knows of one ship (one namespace): the latest of each input."""

    namespace: str = ''
    state: Any = None                  # kcs_interfaces/ShipState (NED, SI)
    path: Any = None                   # kcs_interfaces/WaypointPath
    status: Dict[str, Any] = field(default_factory=dict)   # status topic -> GuidanceStatus
    current: Optional[Tuple[float, float]] = None   # (speed [m/s], to-direction NED [rad])
    track_enu: Deque[Tuple[float, float]] = field(
        default_factory=lambda: deque(maxlen=TRACK_POINTS))
    last_step: int = -1
    series_step: int = -1              # the last step whose series row was given

    @property
    def base_frame(self) -> str:
        return f'{self.namespace.strip("/")}/{m.FRAME_BASE}' if self.namespace.strip('/') \
            else m.FRAME_BASE

    def topic(self, leaf: str) -> str:
        """Foxglove topic of this ship: ``<ns>/kcs/viz/<leaf>``."""
        return f'{self.namespace.rstrip("/")}/kcs/viz/{leaf}'

    def on_state(self, msg) -> bool:
        """Keep a ShipState; False (and nothing kept) if it is not finite or is a re-offer.

        A reset of the simulator (its ~/reset service, e.g. the path node's set_start) starts a
        new track: a step below the last one, or the same step at another pose (a reset while
        the simulator held step 0 publishes a new state 0). A re-offer repeats the last state.
        """
        values = (msg.x_north_m, msg.y_east_m, msg.heading_rad)
        if not all(math.isfinite(v) for v in values):
            return False
        step = int(msg.step)
        same_step = step == self.last_step and self.state is not None
        if step < self.last_step or (same_step and not _same_pose(self.state, msg)):
            self.track_enu.clear()             # the simulator was reset: a new track
            self.status.clear()                # the statuses answered the old track
            self.series_step = -1
        elif same_step:
            self.state = msg
            return False
        self.last_step = int(msg.step)
        self.state = msg
        self.track_enu.append((float(msg.y_east_m), float(msg.x_north_m)))
        return True

    def series_due(self) -> bool:
        """True once per step of a track, when the latest state and the obeyed controller's
        status are of the same step: the series row of that step can be given. Called on a
        state and on a status, since either may arrive second (a bridge whose executor finds
        both ready takes them in its own order)."""
        status = self.active_status()
        if self.state is None or status is None:
            return False
        step = int(self.state.step)
        if int(status.step) != step or step == self.series_step:
            return False
        self.series_step = step
        return True

    def active_status(self):
        """The status of the controller that was obeyed (else any status received)."""
        if self.state is not None:
            topic = m.STATUS_TOPIC_OF.get(str(self.state.controller))
            if topic in self.status:
                return self.status[topic]
        return next(iter(self.status.values()), None)


def ship_pose(state) -> PoseInFrame:
    """The ship's pose in `map` (ENU) from a ShipState: equals /kcs/odom's pose."""
    east, north, qz, qw = m.enu_pose(state.x_north_m, state.y_east_m, state.heading_rad)
    t = m.stamp_to_seconds(state.header.stamp)
    return PoseInFrame(timestamp=stamp(t), frame_id=m.FRAME_MAP,
                       pose=Pose(position=Vector3(x=east, y=north, z=0.0),
                                 orientation=Quaternion(x=0.0, y=0.0, z=qz, w=qw)))


def ship_transform(view: ShipView) -> FrameTransforms:
    """map -> <ns>base_link of the latest state."""
    s = view.state
    east, north, qz, qw = m.enu_pose(s.x_north_m, s.y_east_m, s.heading_rad)
    return FrameTransforms(transforms=[FrameTransform(
        timestamp=stamp(m.stamp_to_seconds(s.header.stamp)), parent_frame_id=m.FRAME_MAP,
        child_frame_id=view.base_frame, translation=Vector3(x=east, y=north, z=0.0),
        rotation=Quaternion(x=0.0, y=0.0, z=qz, w=qw))])


def hull_outline_body_m(length_m: float = c.L_M, beam_m: float = c.B_M) -> np.ndarray:
    """Closed waterline outline in the body frame FLU [m]: a pointed bow, a square stern.

    (K, 2) points x forward, y to port; midship at the origin; to scale.
    """
    half_l, half_b = length_m / 2.0, beam_m / 2.0
    bow_start = half_l - 0.15 * length_m
    xs = np.linspace(bow_start, half_l, 8)
    # The bow narrows from the full beam to a point along a parabola.
    bow_y = half_b * (1.0 - ((xs - bow_start) / (half_l - bow_start)) ** 2)
    starboard = [(-half_l, -half_b)] + [(x, -y) for x, y in zip(xs, bow_y)]
    port = [(x, y) for x, y in zip(xs[::-1], bow_y[::-1])][1:] + [(-half_l, half_b)]
    return np.array(starboard + port)


def body_to_map(points_body: np.ndarray, east_m: float, north_m: float,
                yaw_enu_rad: float) -> np.ndarray:
    """(K, 2) body FLU points [m] placed at (east, north) with ENU yaw [rad]."""
    cy, sy = math.cos(yaw_enu_rad), math.sin(yaw_enu_rad)
    rot = np.array([[cy, -sy], [sy, cy]])
    return np.asarray(points_body, dtype=float) @ rot.T + np.array([east_m, north_m])


def rudder_body_m(rudder_angle_rad: float) -> np.ndarray:
    """The rudder as a line in the body frame FLU [m], hinged at the stern.

    Positive delta turns the ship to starboard: the trailing edge swings to starboard (-y).
    """
    chord = RUDDER_CHORD_M * RUDDER_DRAW_SCALE
    hinge = np.array([-c.L_M / 2.0, 0.0])
    edge = hinge + chord * np.array([-math.cos(rudder_angle_rad), -math.sin(rudder_angle_rad)])
    return np.vstack([hinge, edge])


def ship_entity(view: ShipView) -> SceneEntity:
    """The hull outline, heading arrow, rudder and a label of the latest state."""
    s = view.state
    east, north = float(s.y_east_m), float(s.x_north_m)
    yaw = m.enu_yaw_rad(s.heading_rad)
    hull = body_to_map(hull_outline_body_m(), east, north, yaw)
    rudder = body_to_map(rudder_body_m(s.rudder_angle_rad), east, north, yaw)
    bow = body_to_map(np.array([[c.L_M / 2.0, 0.0]]), east, north, yaw)[0]
    label = f'{view.namespace or "kcs"} {s.controller} {math.degrees(s.rudder_angle_rad):+.1f}deg'
    return SceneEntity(
        timestamp=stamp(m.stamp_to_seconds(s.header.stamp)), frame_id=m.FRAME_MAP,
        id=f'{view.namespace}ship', metadata=[],
        lines=[LinePrimitive(type=LinePrimitiveLineType.LineLoop, thickness=2.0,
                             scale_invariant=True, points=_points(hull), color=_SHIP),
               LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=3.0,
                             scale_invariant=True, points=_points(rudder), color=_LOOK)],
        arrows=[ArrowPrimitive(pose=_pose(float(bow[0]), float(bow[1]), yaw),
                               shaft_length=0.25 * c.L_M, shaft_diameter=4.0,
                               head_length=0.1 * c.L_M, head_diameter=14.0, color=_SHIP)],
        texts=[TextPrimitive(pose=_pose(east, north, z=30.0), billboard=True, font_size=14.0,
                             scale_invariant=True, color=_SHIP, text=label)])


def track_entity(view: ShipView) -> SceneEntity:
    """The track sailed since the start (or the last reset)."""
    t = m.stamp_to_seconds(view.state.header.stamp) if view.state is not None else 0.0
    pts = np.array(view.track_enu) if view.track_enu else np.zeros((0, 2))
    return SceneEntity(timestamp=stamp(t), frame_id=m.FRAME_MAP, id=f'{view.namespace}track',
                       lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=2.0,
                                            scale_invariant=True, points=_points(pts),
                                            color=_TRACK)])


def path_polyline_enu(path) -> np.ndarray:
    """(M+1, 2) ENU points [m] of a WaypointPath: the start, then every waypoint."""
    xn = [path.start_x_north_m] + list(path.x_north_m)
    ye = [path.start_y_east_m] + list(path.y_east_m)
    return ned_to_enu_xy(xn, ye)


def _circle(center: Sequence[float], radius_m: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius_m * np.cos(a), center[1] + radius_m * np.sin(a)])


def path_entity(view: ShipView, time_s: float) -> SceneEntity:
    """The planned path (start -> waypoints), waypoint spheres and their success circles."""
    poly = path_polyline_enu(view.path)
    lines = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=1.5,
                           scale_invariant=True, points=_points(poly), color=_GREY)]
    lines += [LinePrimitive(type=LinePrimitiveLineType.LineLoop, thickness=1.0,
                            scale_invariant=True, color=_GREY,
                            points=_points(_circle(p, REACH_RADIUS_L * c.L_M)))
              for p in poly[1:]]
    spheres = [SpherePrimitive(pose=_pose(float(p[0]), float(p[1])),
                               size=Vector3(x=20.0, y=20.0, z=20.0), color=_GREY)
               for p in poly[1:]]
    return SceneEntity(timestamp=stamp(time_s), frame_id=m.FRAME_MAP,
                       id=f'{view.namespace}path', lines=lines, spheres=spheres)


def active_segment_enu(path, active_index: int) -> Optional[np.ndarray]:
    """(2, 2) ENU end points [m] of the segment ending at waypoint ``active_index``."""
    poly = path_polyline_enu(path)
    k = int(active_index)
    if not 0 <= k < len(poly) - 1:
        return None
    return poly[k:k + 2]


def lookahead_point_enu(segment: np.ndarray, along_track_m: float,
                        lookahead_m: float) -> np.ndarray:
    """The ILOS lookahead point: ``along + Delta`` down the segment from its start [m, ENU].

    ILOS steers towards this point (Fossen 2021, Ch. 12: psi_d = pi_p - atan(y_e / Delta) is
    the bearing of the point Delta ahead of the ship's projection on the segment).
    """
    a, b = np.asarray(segment[0]), np.asarray(segment[1])
    length = float(np.linalg.norm(b - a))
    if length <= 0.0:
        return b.copy()
    return a + (b - a) / length * (float(along_track_m) + float(lookahead_m))


def guidance_entity(view: ShipView, time_s: float, lookahead_L: float) -> Optional[SceneEntity]:
    """The active segment and the ILOS lookahead point, from the active controller's status."""
    status = view.active_status()
    if status is None or view.path is None:
        return None
    seg = active_segment_enu(view.path, status.active_waypoint_index)
    if seg is None:
        return None
    look = lookahead_point_enu(seg, status.along_track_m, lookahead_L * c.L_M)
    return SceneEntity(
        timestamp=stamp(time_s), frame_id=m.FRAME_MAP, id=f'{view.namespace}guidance',
        lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=4.0,
                             scale_invariant=True, points=_points(seg), color=_ACTIVE)],
        spheres=[SpherePrimitive(pose=_pose(float(look[0]), float(look[1])),
                                 size=Vector3(x=30.0, y=30.0, z=30.0), color=_LOOK)])


def arrow_to_enu(to_direction_ned_rad: float) -> float:
    """ENU yaw [rad] of an arrow pointing towards a NED direction (clockwise from north)."""
    return ssa(math.pi / 2.0 - to_direction_ned_rad)


def disturbance_entity(view: ShipView, time_s: float) -> Optional[SceneEntity]:
    """Wind (from the ShipState: the wind applied) and current arrows, beside the ship.

    The wind arrow points where the air goes (to = from + pi), 10 m per m/s; the current arrow
    where the water goes, 100 m per m/s.
    """
    s = view.state
    arrows = []
    texts = []
    anchor = np.array([float(s.y_east_m) - 1.5 * c.L_M, float(s.x_north_m) + 1.5 * c.L_M])
    if s.wind_speed_mps > 0.0:
        yaw = arrow_to_enu(s.wind_from_rad + math.pi)
        length = WIND_ARROW_M_PER_MPS * s.wind_speed_mps
        arrows.append(ArrowPrimitive(pose=_pose(float(anchor[0]), float(anchor[1]), yaw),
                                     shaft_length=0.75 * length, shaft_diameter=6.0,
                                     head_length=0.25 * length, head_diameter=20.0,
                                     color=_WIND))
        texts.append(TextPrimitive(pose=_pose(float(anchor[0]), float(anchor[1]), z=20.0),
                                   billboard=True, font_size=12.0, scale_invariant=True,
                                   color=_WIND, text=f'wind {s.wind_speed_mps:.1f} m/s from '
                                   f'{math.degrees(s.wind_from_rad) % 360:.0f} deg'))
    if view.current is not None and view.current[0] > 0.0:
        speed, to_rad = view.current
        at = anchor + np.array([0.0, -0.6 * c.L_M])
        length = CURRENT_ARROW_M_PER_MPS * speed
        arrows.append(ArrowPrimitive(pose=_pose(float(at[0]), float(at[1]), arrow_to_enu(to_rad)),
                                     shaft_length=0.75 * length, shaft_diameter=6.0,
                                     head_length=0.25 * length, head_diameter=20.0,
                                     color=_CURRENT))
    if not arrows:
        return None
    return SceneEntity(timestamp=stamp(time_s), frame_id=m.FRAME_MAP,
                       id=f'{view.namespace}disturbance', arrows=arrows, texts=texts)


def scene_update(view: ShipView, lookahead_L: float = LOOKAHEAD_L) -> SceneUpdate:
    """Every entity of one ship for its latest state (entities replace those of the same id)."""
    t = m.stamp_to_seconds(view.state.header.stamp)
    entities = [ship_entity(view), track_entity(view)]
    if view.path is not None:
        entities.append(path_entity(view, t))
    for extra in (guidance_entity(view, t, lookahead_L), disturbance_entity(view, t)):
        if extra is not None:
            entities.append(extra)
    return SceneUpdate(entities=entities)


def series_row(view: ShipView) -> Dict[str, Any]:
    """The Plot panel's row of the latest state (JSON; SERIES_SCHEMA)."""
    s = view.state
    row: Dict[str, Any] = {
        'time_s': m.stamp_to_seconds(s.header.stamp), 'step': int(s.step),
        'rudder_command_deg': math.degrees(s.rudder_command_rad),
        'rudder_angle_deg': math.degrees(s.rudder_angle_rad),
        'speed_mps': float(s.speed_mps), 'controller': str(s.controller),
    }
    status = view.active_status()
    if status is not None and math.isfinite(status.cross_track_error_m):
        row['cross_track_error_m'] = float(status.cross_track_error_m)
        row['cross_track_error_L'] = float(status.cross_track_error_m) / c.L_M
        row['heading_error_deg'] = math.degrees(ssa(status.desired_heading_rad - s.heading_rad))
    return row
