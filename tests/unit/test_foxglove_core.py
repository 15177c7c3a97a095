"""Unit tests of the live view's conversions (`kcs_foxglove.foxglove_core`, no ROS graph)."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('foxglove')

from foxglove_client import decode_sdk_message as decode  # noqa: E402


def _state(x_L=3.0, y_L=4.0, psi=0.5, delta=0.1, step=3, t=16.7, wind=(0.0, 0.0)):
    from kcs_common import messages as m

    return m.ship_state_msg(np.array([1.0, 0.0, 0.0, x_L, y_L, psi, delta]), step=step,
                            time_s=t, rudder_command_rad=delta, controller='pd',
                            wind_speed_mps=wind[0], wind_from_rad=wind[1])


def test_ship_pose_equals_odometry():
    from kcs_foxglove import foxglove_core as fc
    from kcs_common import messages as m

    for psi in (-3.0, -0.4, 0.0, 0.5, 2.9, 3.14):
        s = np.array([1.0, 0.0, 0.0, 3.0, -4.0, psi, 0.1])
        odom = m.odometry_msg(s, 12.5).pose.pose
        msg = m.ship_state_msg(s, step=1, time_s=12.5, rudder_command_rad=0.0, controller='pd')
        pose = decode(fc.ship_pose(msg)).pose
        assert pose.position.x == pytest.approx(odom.position.x, abs=1e-9)
        assert pose.position.y == pytest.approx(odom.position.y, abs=1e-9)
        # q and -q are the same rotation.
        sign = 1.0 if pose.orientation.w * odom.orientation.w >= 0 else -1.0
        assert sign * pose.orientation.z == pytest.approx(odom.orientation.z, abs=1e-12)
        assert sign * pose.orientation.w == pytest.approx(odom.orientation.w, abs=1e-12)


def test_hull_to_scale_and_rudder_to_starboard():
    from kcs_foxglove import foxglove_core as fc
    from kcs_sim import constants as c

    hull = fc.hull_outline_body_m()
    assert hull[:, 0].max() - hull[:, 0].min() == pytest.approx(c.L_M)
    assert hull[:, 1].max() - hull[:, 1].min() == pytest.approx(c.B_M)
    # Positive rudder (turns to starboard): the trailing edge swings to starboard, -y in FLU.
    edge = fc.rudder_body_m(math.radians(20.0))[1]
    assert edge[0] < -c.L_M / 2 and edge[1] < 0.0
    # A ship heading east (psi = 90 deg): its bow lies east of midship in the map (ENU).
    placed = fc.body_to_map(np.array([[c.L_M / 2, 0.0]]), 100.0, 200.0,
                            fc.arrow_to_enu(math.pi / 2))
    np.testing.assert_allclose(placed[0], [100.0 + c.L_M / 2, 200.0], atol=1e-9)


def test_lookahead_point_and_active_segment():
    from kcs_foxglove import foxglove_core as fc
    from kcs_common import messages as m

    path = m.waypoint_path_msg('t', (0.0, 0.0), [[10.0, 0.0], [10.0, 10.0]])
    seg = fc.active_segment_enu(path, 1)
    from kcs_sim import constants as c
    np.testing.assert_allclose(seg, [[0.0, 10 * c.L_M], [10 * c.L_M, 10 * c.L_M]])
    look = fc.lookahead_point_enu(seg, along_track_m=100.0, lookahead_m=2 * c.L_M)
    np.testing.assert_allclose(look, [100.0 + 2 * c.L_M, 10 * c.L_M])
    assert fc.active_segment_enu(path, 2) is None


def test_scene_has_every_entity_and_wind_points_downwind():
    from kcs_interfaces.msg import GuidanceStatus
    from kcs_foxglove import foxglove_core as fc
    from kcs_common import messages as m

    view = fc.ShipView()
    # A northerly (from 0 rad) blows south: the arrow's ENU yaw is -90 deg.
    assert view.on_state(_state(wind=(15.0, 0.0)))
    view.path = m.waypoint_path_msg('t', (0.0, 0.0), [[10.0, 0.0], [20.0, 5.0]])
    view.status[m.TOPIC_GUIDANCE] = GuidanceStatus(step=3, cross_track_error_m=-12.0,
                                                   along_track_m=500.0, desired_heading_rad=0.4)
    update = decode(fc.scene_update(view))
    ids = [e.id for e in update.entities]
    assert ids == ['ship', 'track', 'path', 'guidance', 'disturbance']
    wind = update.entities[-1].arrows[0].pose.orientation
    assert 2 * math.atan2(wind.z, wind.w) == pytest.approx(-math.pi / 2)
    row = fc.series_row(view)
    assert row['cross_track_error_m'] == -12.0           # signed, as the status says
    assert row['heading_error_deg'] == pytest.approx(math.degrees(0.4 - 0.5))
    assert row['time_s'] == pytest.approx(16.7)


def test_track_restarts_on_reset_and_bad_states_are_ignored():
    from kcs_foxglove import foxglove_core as fc

    view = fc.ShipView(namespace='/ship2')
    for k in range(5):
        assert view.on_state(_state(x_L=float(k), step=k, t=5.6 * k))
    assert not view.on_state(_state(x_L=4.0, step=4, t=22.4))   # a re-offer adds nothing
    assert not view.on_state(_state(x_L=float('nan'), step=5))
    assert len(view.track_enu) == 5
    assert view.on_state(_state(x_L=0.0, step=0, t=0.0))      # reset: a new track
    assert len(view.track_enu) == 1
    assert view.topic('scene') == '/ship2/kcs/viz/scene'
    assert view.base_frame == 'ship2/base_link'


def test_a_reset_while_the_simulator_holds_step_0_starts_a_new_track():
    """The path node's set_start: state 0 at the origin, then ~/reset publishes a new state 0
    at the scenario's start. The track must not run from the origin to the start."""
    from kcs_foxglove import foxglove_core as fc

    view = fc.ShipView()
    assert view.on_state(_state(x_L=0.0, y_L=0.0, psi=0.0, step=0, t=0.0))
    assert not view.on_state(_state(x_L=0.0, y_L=0.0, psi=0.0, step=0, t=0.0))  # re-offer
    assert len(view.track_enu) == 1
    assert view.on_state(_state(x_L=14.0, y_L=0.0, psi=1.57, step=0, t=0.0))   # the reset
    assert not view.on_state(_state(x_L=14.0, y_L=0.0, psi=1.57, step=0, t=0.0))
    for k in range(1, 4):
        assert view.on_state(_state(x_L=14.0, y_L=0.1 * k, psi=1.57, step=k, t=5.6 * k))
    from kcs_sim import constants as c
    north_L = [north / c.L_M for _, north in view.track_enu]
    assert north_L == pytest.approx([14.0] * 4)                   # no point at the origin
    # What the client draws: the track entity of the scene holds the new track only.
    track = next(e for e in decode(fc.scene_update(view)).entities if e.id == 'track')
    assert [p.y / c.L_M for p in track.lines[0].points] == pytest.approx([14.0] * 4)
    assert decode(fc.ship_pose(view.state)).pose.position.y == pytest.approx(14.0 * c.L_M)


def test_a_mid_run_reset_restarts_the_track_at_the_new_start():
    from kcs_foxglove import foxglove_core as fc
    from kcs_sim import constants as c

    view = fc.ShipView()
    for k in range(30):
        assert view.on_state(_state(x_L=0.5 * k, y_L=0.0, step=k, t=5.6 * k))
    assert view.on_state(_state(x_L=14.0, y_L=2.0, step=0, t=0.0))   # reset mid-run
    assert view.on_state(_state(x_L=14.0, y_L=2.1, step=1, t=5.6))
    assert np.array(view.track_enu) / c.L_M == pytest.approx(
        np.array([[2.0, 14.0], [2.1, 14.0]]))


def _layout_topics(layout: dict) -> set:
    topics = set()
    for panel_id, cfg in layout['configById'].items():
        topics |= set(cfg.get('topics', {}))
        topics |= {p['value'].split('.')[0] for p in cfg.get('paths', [])}
        if 'topicPath' in cfg:
            topics.add(cfg['topicPath'])
    return topics


def _layout_fields(layout: dict) -> set:
    return {p['value'] for cfg in layout['configById'].values() for p in cfg.get('paths', [])}


def _panels(node) -> set:
    if isinstance(node, str):
        return {node}
    return _panels(node['first']) | _panels(node['second'])


def test_shipped_layouts_name_what_the_bridge_and_the_bags_carry():
    """What can be checked without the Foxglove app: JSON, panel tree, topics and fields."""
    import json

    from kcs_foxglove import foxglove_core as fc
    from kcs_interfaces.msg import GuidanceStatus, ShipState
    from kcs_common import messages as m
    from roskit import ROOT

    folder = ROOT / 'ros2_ws/src/kcs_foxglove/layouts'
    live = json.loads((folder / 'kcs_live.json').read_text())
    bag = json.loads((folder / 'kcs_bag.json').read_text())
    for layout in (live, bag):
        assert _panels(layout['layout']) == set(layout['configById'])
    view = fc.ShipView()
    assert _layout_topics(live) == {view.topic(t) for t in ('scene', 'tf', 'series')}
    assert {f.split('.', 1)[1] for f in _layout_fields(live)} <= \
        set(fc.SERIES_SCHEMA['properties'])
    # The bag layout: topics the recorder writes, fields of their messages.
    assert _layout_topics(bag) <= {m.TOPIC_ODOM, m.TOPIC_PATH_ENU, m.TOPIC_STATE,
                                   *m.STATUS_TOPICS}
    fields = {m.TOPIC_STATE: ShipState.get_fields_and_field_types(),
              **{t: GuidanceStatus.get_fields_and_field_types() for t in m.STATUS_TOPICS}}
    for path in _layout_fields(bag):
        topic, name = path.split('.', 1)
        assert name in fields[topic], path


def test_a_series_row_is_due_once_per_step_whichever_of_state_and_status_comes_first():
    """A loaded bridge's executor may take step k's status before step k's state: the row of
    step k must still be given (it once was not: only rows whose status came second), once."""
    from kcs_interfaces.msg import GuidanceStatus
    from kcs_foxglove import foxglove_core as fc
    from kcs_common import messages as m

    def status(k, cte=-5.0):
        return GuidanceStatus(step=k, cross_track_error_m=cte, desired_heading_rad=0.0)

    view = fc.ShipView()
    assert not view.series_due()                          # nothing yet
    assert view.on_state(_state(step=0, t=0.0))
    view.status[m.TOPIC_GUIDANCE] = status(0)
    assert view.series_due() and not view.series_due()    # state first, then status: once
    view.status[m.TOPIC_GUIDANCE] = status(1)             # status of step 1 first
    assert not view.series_due()                          # its state is not in yet
    assert view.on_state(_state(x_L=3.1, step=1, t=5.6))
    assert view.series_due()                              # the state completes it
    assert fc.series_row(view)['cross_track_error_m'] == -5.0
    assert not view.on_state(_state(x_L=3.1, step=1, t=5.6))   # a re-offer
    view.status[m.TOPIC_GUIDANCE] = status(1)             # and its repeated status
    assert not view.series_due()                          # no second row of step 1
    assert view.on_state(_state(x_L=9.0, step=0, t=0.0))  # a reset: the old status is gone
    assert view.status == {} and not view.series_due()
    view.status[m.TOPIC_GUIDANCE] = status(0, cte=2.0)
    assert view.series_due() and fc.series_row(view)['cross_track_error_m'] == 2.0
