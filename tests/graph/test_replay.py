"""Tests of `ros2 run kcs_recording replay` and of the bag checks of bag_io (headless)."""
from __future__ import annotations

import re
import shutil
import time
from pathlib import Path

import pytest

import roskit
from bagkit import GAPS_S, START, read_all, recorder_has, state_bag, write_bag

pytestmark = pytest.mark.ros


class Listener:
    """Keeps (monotonic receive time, message) for /kcs/state and /clock; the path latched.

    With history, as the recorder subscribes: the replay starts when its side of the DDS match
    is complete, and a volatile reader whose own side completes later may drop the first."""

    def __init__(self, node):
        from rosgraph_msgs.msg import Clock

        from kcs_interfaces.msg import ShipState, WaypointPath
        from kcs_common.node_utils import QOS_HISTORY, QOS_LATCHED

        self.states, self.clocks, self.paths = [], [], []
        node.create_subscription(ShipState, '/kcs/state',
                                 lambda msg: self.states.append((time.monotonic(), msg)),
                                 QOS_HISTORY)
        node.create_subscription(Clock, '/clock',
                                 lambda msg: self.clocks.append((time.monotonic(), msg)),
                                 QOS_HISTORY)
        node.create_subscription(WaypointPath, '/kcs/path', self.paths.append, QOS_LATCHED)


def test_replay_keeps_order_and_spacing(node_process, ros_node, tmp_path):
    import numpy as np

    bag, times = state_bag(tmp_path / 'bag')
    listener = Listener(ros_node)
    rate = 10.0
    rep = node_process('kcs_recording', 'replay', params={'bag': str(bag), 'rate': rate,
                                                    **START})
    ex = ros_node.executor_
    n = len(times)
    assert roskit.wait_until(lambda: len(listener.states) == n and not rep.alive(), 60,
                             executor=ex), rep.output()
    assert rep.wait_exit(10) == 0, rep.output()
    assert 'replayed' in rep.output()

    # The recorded stream, in order, with its clock.
    assert [msg.step for _, msg in listener.states] == list(range(n))
    assert [msg.x_north_m for _, msg in listener.states] == [100.0 * k for k in range(n)]
    clock_s = [msg.clock.sec + msg.clock.nanosec * 1e-9 for _, msg in listener.clocks]
    assert clock_s == pytest.approx(times, abs=1e-9)
    assert len(listener.paths) == 1 and listener.paths[0].name == 'line'

    # The spacing: bag time / rate. Loose bounds (a shared machine), but the pattern must show:
    # the total duration within +-50 %, every long gap longer than every short one.
    arrival = np.array([t for t, _ in listener.states])
    gaps = np.diff(arrival)
    expected = np.array(GAPS_S) / rate
    total = arrival[-1] - arrival[0]
    assert 0.5 * expected.sum() <= total <= 1.5 * expected.sum()
    long_gaps = gaps[expected >= 1.5 / rate]
    short_gaps = gaps[expected <= 0.5 / rate]
    assert long_gaps.min() > short_gaps.max()
    assert np.corrcoef(gaps, expected)[0, 1] > 0.9


def test_replay_loops_and_latches_the_path(node_process, ros_node, tmp_path):
    from rclpy.qos import DurabilityPolicy

    bag, times = state_bag(tmp_path / 'bag')
    listener = Listener(ros_node)
    rep = node_process('kcs_recording', 'replay', params={'bag': str(bag), 'rate': 100.0,
                                                    'loop': True, 'publish_clock': False,
                                                    **START})
    ex = ros_node.executor_
    n = len(times)
    assert roskit.wait_until(lambda: len(listener.states) >= 2 * n + 1, 60, executor=ex), \
        rep.output()
    steps = [msg.step for _, msg in listener.states]
    assert steps[: 2 * n] == list(range(n)) * 2
    assert rep.alive()
    assert listener.clocks == []                  # publish_clock:=false
    infos = ros_node.get_publishers_info_by_topic('/kcs/path')
    assert infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                         for i in infos)
    assert rep.stop() == 0


# --- refusing bad recordings ------------------------------------------------------------------
@pytest.fixture
def good_bag(tmp_path):
    bag, _ = state_bag(tmp_path / 'good')
    return bag


def _truncate(bag: Path, dest: Path) -> Path:
    shutil.copytree(bag, dest)
    mcap = next(dest.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    return mcap


def test_open_bag_names_the_file_of_every_bad_recording(good_bag, tmp_path):
    from kcs_recording.bag_io import BagError, open_bag, read_run

    info = open_bag(good_bag)
    assert info.topic_counts == {'/kcs/path': 1, '/clock': 13, '/kcs/state': 13}
    run = read_run(good_bag)
    assert run.state.step.tolist() == list(range(13))
    assert run.path.name == 'line' and run.path.waypoints_L.shape == (2, 2)

    missing = tmp_path / 'missing'
    with pytest.raises(BagError, match=f'{missing}: no such recording'):
        open_bag(missing)

    mcap = _truncate(good_bag, tmp_path / 'cut')
    with pytest.raises(BagError, match=str(mcap)):
        open_bag(tmp_path / 'cut')

    unfinished = tmp_path / 'unfinished'
    shutil.copytree(good_bag, unfinished)
    (unfinished / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match='not finished'):
        open_bag(unfinished)

    plain = tmp_path / 'notes'
    plain.mkdir()
    (plain / 'readme.txt').write_text('hello')
    with pytest.raises(BagError, match=f'{plain}: not a rosbag2 folder'):
        open_bag(plain)
    with pytest.raises(BagError, match='not a rosbag2 folder'):
        open_bag(plain / 'readme.txt')

    sqlite = tmp_path / 'sqlite'
    shutil.copytree(good_bag, sqlite)
    meta = sqlite / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('storage_identifier: mcap',
                                             'storage_identifier: sqlite3'))
    with pytest.raises(BagError, match="storage 'sqlite3' is not MCAP"):
        open_bag(sqlite)

    numbered = tmp_path / 'numbered'
    shutil.copytree(good_bag, numbered)
    meta = numbered / 'metadata.yaml'
    text, n = re.subn(r'relative_file_paths:\n(\s*- [^\n]*\n)+', 'relative_file_paths: 5\n',
                      meta.read_text())
    assert n == 1
    meta.write_text(text)
    with pytest.raises(BagError, match=r'relative_file_paths must be a list of file names, '
                       r'got 5'):
        open_bag(numbered)
    from kcs_experiments.compare import main as compare_main
    assert compare_main(['--runs', str(numbered), '--out', str(tmp_path / 'rep')]) == 2

    from rosgraph_msgs.msg import Clock
    foreign = write_bag(tmp_path / 'foreign', [('/clock', Clock(), 1), ('/chatter', Clock(), 2)])
    with pytest.raises(BagError, match=f'{foreign}: no /kcs topics'):
        open_bag(foreign)


def test_replay_refuses_a_project_topic_of_another_type(node_process, tmp_path):
    from std_msgs.msg import String

    from kcs_recording.bag_io import open_bag, type_mismatches

    bag = write_bag(tmp_path / 'strings', [('/kcs/state', String(data='x'), 1)])
    assert type_mismatches(open_bag(bag)) == [
        '/kcs/state: recorded as \'std_msgs/msg/String\', the project publishes '
        'kcs_interfaces/msg/ShipState']
    replay = node_process('kcs_recording', 'replay', params={'bag': str(bag)})
    assert replay.wait_exit(30) == 2
    assert '/kcs/state: recorded as' in replay.output() and 'Traceback' not in replay.output()


def test_replay_refuses_missing_and_truncated_bags(node_process, good_bag, tmp_path):
    mcap = _truncate(good_bag, tmp_path / 'cut')
    cut = node_process('kcs_recording', 'replay', params={'bag': str(tmp_path / 'cut')})
    missing = node_process('kcs_recording', 'replay', params={'bag': str(tmp_path / 'nothing')},
                           name='replay_missing')
    assert cut.wait_exit(30) == 2
    assert str(mcap) in cut.output() and 'truncated' in cut.output()
    assert missing.wait_exit(30) == 2
    assert f"{tmp_path / 'nothing'}: no such recording" in missing.output()


def test_recorded_run_replays_into_an_identical_recording(node_process, ros_node, tmp_path):
    """Replay a bag while recording it: the second bag holds the same messages and times."""

    bag, times = state_bag(tmp_path / 'first')
    rec = node_process('kcs_recording', 'recorder', params={'output': str(tmp_path / 'second')})
    rep = node_process('kcs_recording', 'replay', params={'bag': str(bag), 'rate': 50.0, **START})
    # The replay starts once the recorder subscribed to each topic and is over in under a
    # second: wait on what the recorder wrote, not on matched publishers (gone by then).
    last_ns = int(round(times[-1] * 1e9))
    assert recorder_has(ros_node, '/kcs/state', last_ns, 60), rep.output() + rec.output()
    assert rep.wait_exit(30) == 0, rep.output()
    assert 'starting without' not in rep.output(), rep.output()
    assert rec.stop() == 0
    # Same messages at the same bag times (ties of different topics in any order).
    first = sorted((stamp, topic, t) for topic, t, stamp, _ in read_all(bag))
    second = sorted((stamp, topic, t) for topic, t, stamp, _ in read_all(tmp_path / 'second'))
    assert second == first
