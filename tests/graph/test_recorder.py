"""Tests of `ros2 run kcs_recording recorder` and the bag timestamp rule (headless)."""
from __future__ import annotations

import math
import signal
from pathlib import Path

import pytest

import roskit
from bagkit import (read_all, recorder_has, recorder_listens, steps_on_disk,
                    wait_on_disk, wait_recorder)

pytestmark = pytest.mark.ros


# --- pure parts: the bag timeline -------------------------------------------------------
def test_cdr_time_reads_the_leading_stamp():
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from kcs_interfaces.msg import ShipState
    from kcs_recording.bag_io import cdr_time_ns

    state = ShipState()
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 345
    assert cdr_time_ns(serialize_message(state)) == 12_000_000_345
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 3, 7
    assert cdr_time_ns(serialize_message(clock)) == 3_000_000_007
    with pytest.raises(ValueError):
        cdr_time_ns(b'\x00\x01\x00\x00')


def test_log_clock_is_sim_time_and_survives_a_reset():
    from kcs_recording.bag_io import LogClock

    log = LogClock()
    assert log.stamp_ns(None) == 0                 # before any time: 0
    log.on_clock(100)
    assert log.stamp_ns(None) == 100               # no stamp: the latest simulation time
    log.on_sim_stamp(200)                          # a state ahead of its /clock message
    assert log.stamp_ns(200) == 200 and log.now_ns() == 200
    log.on_clock(200)                              # ... its /clock arrives: no change
    assert log.now_ns() == 200
    assert log.stamp_ns(150) == 150                # a late message keeps its own stamp
    assert log.stamp_ns(0) == 200                  # unset header: latest simulation time
    assert log.stamp_ns(1_700_000_000 * 10**9) == 200   # wall-clock stamp: not sim time
    log.on_clock(300)
    log.on_clock(0)                                # simulator reset: the clock goes back
    assert log.now_ns() == 300 and log.resets == 1
    log.on_clock(50)
    assert log.now_ns() == 350 and log.stamp_ns(50) == 350   # continues, monotonic


# --- helpers ------------------------------------------------------------------------------
class GatedController:
    """Constant-rudder controller that answers only once ``go`` is set (the recorder listens).

    It stops answering after state ``last_step``: the lockstep simulator then publishes nothing
    more (a long command timeout), so what the test saw is everything that was published.
    """

    def __init__(self, node, rudder_rad: float, last_step: int):
        from kcs_interfaces.msg import RudderCommand, ShipState
        from kcs_common.messages import TOPIC_RUDDER, TOPIC_STATE
        from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

        self.node = node
        self.RudderCommand = RudderCommand
        self.rudder_rad = rudder_rad
        self.last_step = last_step
        self.seen = []          # every /kcs/state message received, re-offers included
        self.answered = set()
        self.go = False
        self.pub = node.create_publisher(RudderCommand, TOPIC_RUDDER, QOS_HISTORY)
        node.create_subscription(ShipState, TOPIC_STATE, self._on_state, QOS_STREAM)

    def _on_state(self, msg) -> None:
        previous = self.seen[-1].step if self.seen else None
        self.seen.append(msg)
        if msg.step > self.last_step or not self.go:
            return   # until `go`, the simulator re-offers state 0 and nobody answers
        if msg.step in self.answered and msg.step != previous:
            return
        # The same state again is a re-offer: our answer may have been lost (published before
        # the simulator's side of the match completed), so it is answered again, as the PD and
        # DDPG nodes do.
        self.answered.add(msg.step)
        self.pub.publish(self.RudderCommand(header=msg.header, rudder_angle_rad=self.rudder_rad,
                                            source='pd', step=msg.step))

    @property
    def last_seen_step(self) -> int:
        return self.seen[-1].step if self.seen else -1


# --- node tests -------------------------------------------------------------------------
def test_short_run_is_recorded_completely_with_schemas(node_process, ros_node, tmp_path):
    bag = tmp_path / 'runs' / 'straight_calm_pd'
    n_steps = 40
    rudder = math.radians(10.0)
    ctrl = GatedController(ros_node, rudder, last_step=n_steps)
    rec = node_process('kcs_recording', 'recorder', params={'output': str(bag)})
    sim = node_process('kcs_sim', 'simulator', params={'command_timeout_s': 600.0})
    ex = ros_node.executor_
    assert recorder_listens(ros_node, ['/kcs/state', '/clock', '/kcs/odom']), rec.output()
    ctrl.go = True
    assert roskit.wait_until(lambda: ctrl.last_seen_step == n_steps + 1, 60, executor=ex), \
        sim.output() + rec.output()
    # The simulator waits for an answer to state n+1 that never comes: it is idle now. Stop it
    # once the recorder wrote that last state (a sample lost on the way is repaired by the
    # simulator's reliable writer, which must still exist for that).
    last = ctrl.seen[-1].header.stamp
    assert recorder_has(ros_node, '/kcs/state', last.sec * 10**9 + last.nanosec), \
        rec.output()
    assert sim.stop() == 0
    assert rec.alive(), rec.output()
    assert rec.stop() == 0, rec.output()
    out = rec.output()
    assert 'recorded' in out and str(bag) in out
    _assert_recorded_completely(bag, ctrl, out, n_steps, rudder)
    _assert_mcap_schemas(bag)


def _assert_recorded_completely(bag: Path, ctrl: GatedController, out: str, n_steps: int,
                                rudder: float) -> None:
    """Every state and command the controller saw is in the bag, at its simulation time."""
    assert (bag / 'metadata.yaml').is_file()
    msgs = read_all(bag)                      # every message decodes
    states = [msg for topic, _, _, msg in msgs if topic == '/kcs/state']
    seen_after_0 = [s.step for s in ctrl.seen if s.step > 0]
    rec_after_0 = [s.step for s in states if s.step > 0]
    assert rec_after_0 == seen_after_0 == list(range(1, n_steps + 2))
    # State 0 is re-offered every 0.5 s until answered: how many copies each subscriber caught
    # depends on when it was matched; at least one.
    assert sum(s.step == 0 for s in states) >= 1
    assert f'/kcs/state: {len(states)}' in out  # the printed summary
    # Constant rudder: every applied command after the first answer is the scripted one.
    assert all(s.rudder_command_rad == pytest.approx(rudder) for s in states if s.step >= 2)
    topics = {topic for topic, _, _, _ in msgs}
    assert {'/clock', '/kcs/state', '/kcs/odom', '/kcs/rudder_command'} <= topics
    commands = [msg for topic, _, _, msg in msgs if topic == '/kcs/rudder_command']
    # One answer per step; state 0 may have been answered more than once (a re-offer is
    # answered again, in case the first answer did not reach the simulator).
    steps = [c.step for c in commands]
    zeros = steps.count(0)
    assert zeros >= 1 and steps == [0] * zeros + list(range(1, n_steps + 1)), steps

    # Bag timestamps = simulation time: each state is logged at its own header stamp.
    for topic, _, stamp, msg in msgs:
        if topic == '/kcs/state':
            assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    stamps = [stamp for _, _, stamp, _ in msgs]
    assert stamps == sorted(stamps) and stamps[-1] > 0


def _assert_mcap_schemas(bag: Path) -> None:
    """The MCAP carries the schemas of the project's messages (Foxglove, mcap tools)."""
    from mcap.reader import make_reader

    with open(next(bag.glob('*.mcap')), 'rb') as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert {'kcs_interfaces/msg/ShipState', 'kcs_interfaces/msg/RudderCommand',
            'rosgraph_msgs/msg/Clock'} <= set(schemas)
    text = schemas['kcs_interfaces/msg/ShipState'].data.decode()
    assert 'float64 rudder_command_rad' in text and 'MSG: std_msgs/Header' in text
    assert schemas['kcs_interfaces/msg/ShipState'].encoding == 'ros2msg'


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_interrupted_recording_is_readable(node_process, ros_node, tmp_path, sig):
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from kcs_interfaces.msg import ShipState, Wind
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_LATCHED, QOS_STREAM

    # A latched path published before the recorder exists must still be recorded.
    pub_path = ros_node.create_publisher(type(m.waypoint_path_msg('x', (0, 0), [[1, 0]])),
                                         m.TOPIC_PATH, QOS_LATCHED)
    pub_path.publish(m.waypoint_path_msg('line', (0.0, 0.0), [[10.0, 0.0], [20.0, 0.0]]))
    # Deep publisher histories: a burst must not overwrite samples not yet acknowledged.
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub_state = ros_node.create_publisher(ShipState, m.TOPIC_STATE, deep)
    pub_clock = ros_node.create_publisher(Clock, m.TOPIC_CLOCK, deep)
    pub_wind = ros_node.create_publisher(Wind, m.TOPIC_WIND, QOS_STREAM)
    bag = tmp_path / 'bag'
    rec = node_process('kcs_recording', 'recorder',
                       params={'output': str(bag), 'topics': ['/kcs/state', '/kcs/path',
                                                              '/clock']})
    ex = ros_node.executor_
    pubs = (pub_path, pub_state, pub_clock)
    assert roskit.wait_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 30,
                             executor=ex), rec.output()
    assert recorder_listens(ros_node, ['/kcs/state', '/clock', '/kcs/path']), rec.output()
    assert pub_path.wait_for_all_acked(Duration(seconds=10.0))
    n = 300   # a burst: hundreds of messages in well under a second
    clocks, states = [], []
    for k in range(n):
        t = 0.5 * k
        clocks.append(m.clock_msg(t))
        s = ShipState(step=k)
        s.header.stamp = m.seconds_to_stamp(t)
        states.append(s)
    pub_wind.publish(Wind(speed_mps=3.0))
    for c, s in zip(clocks, states):
        pub_clock.publish(c)
        pub_state.publish(s)
    # Acknowledged = in the recorder's reader: it must be in the bag after the signal.
    assert pub_state.wait_for_all_acked(Duration(seconds=10.0))
    assert pub_clock.wait_for_all_acked(Duration(seconds=10.0))
    rec._signal_group(sig)
    assert rec.wait_exit(20) == 0, rec.output()

    msgs = read_all(bag)
    got = [msg.step for topic, _, _, msg in msgs if topic == '/kcs/state']
    assert got == list(range(n))
    paths = [msg for topic, _, _, msg in msgs if topic == '/kcs/path']
    assert len(paths) == 1 and paths[0].name == 'line'
    assert not any(topic == '/kcs/wind' for topic, _, _, _ in msgs)   # not in `topics`
    assert sum(topic == '/clock' for topic, _, _, _ in msgs) == n


def test_existing_destination_is_refused(node_process, tmp_path):
    bag = tmp_path / 'exists'
    bag.mkdir()
    rec = node_process('kcs_recording', 'recorder', params={'output': str(bag)})
    assert rec.wait_exit(30) == 2
    assert str(bag) in rec.output() and 'exists' in rec.output()


def test_unwritable_destination_is_refused(node_process, tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    bag = blocker / 'bag'
    rec = node_process('kcs_recording', 'recorder', params={'output': str(bag)})
    assert rec.wait_exit(30) == 2
    assert str(bag) in rec.output() and 'cannot be written' in rec.output()
    missing = node_process('kcs_recording', 'recorder', name='recorder_no_output')
    assert missing.wait_exit(30) == 2
    assert "invalid parameter 'output'" in missing.output()


def test_sigkilled_recording_keeps_what_it_had_flushed(node_process, ros_node, tmp_path):
    """SIGKILL during a steady stream: `recover` keeps every state that was on disk before the
    kill (the recorder flushes its chunks every FLUSH_PERIOD_S by itself), as one prefix."""
    from kcs_interfaces.msg import ShipState
    from kcs_recording.bag_io import BagError, open_bag, read_run
    from kcs_recording.recover import main as recover_main
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY

    pub = ros_node.create_publisher(ShipState, m.TOPIC_STATE, QOS_HISTORY)
    bag = tmp_path / 'killed'
    rec = node_process('kcs_recording', 'recorder', params={'output': str(bag),
                                                            'topics': ['/kcs/state']})
    ex = ros_node.executor_
    assert recorder_listens(ros_node, ['/kcs/state']), rec.output()

    def send(n):
        for _ in range(n):
            s = ShipState(step=send.k)
            s.header.stamp = m.seconds_to_stamp(0.1 * send.k)
            pub.publish(s)
            send.k += 1
            roskit.wait_until(lambda: False, 0.01, executor=ex)   # pace the stream, 100 Hz
    send.k = 0
    send(200)
    flushed = send.k - 1
    assert wait_on_disk(bag, flushed), (steps_on_disk(bag)[-3:], rec.output())
    send(100)                                # the stream goes on up to the kill
    rec._signal_group(signal.SIGKILL)
    assert rec.wait_exit(10) is not None
    with pytest.raises(BagError, match='recover'):
        open_bag(bag)                                       # unfinished: says how to recover

    assert recover_main([str(bag)]) == 0
    run = read_run(tmp_path / 'killed_recovered')
    steps = run.state.step.tolist()
    assert steps == list(range(len(steps)))                 # a prefix, nothing missing inside
    assert flushed < len(steps) <= send.k, (flushed, len(steps), send.k)
    print(f'\nSIGKILL: {send.k} states sent, {len(steps)} recovered (the first {flushed + 1} '
          f'were on disk before the kill)')
    assert recover_main([str(bag)]) == 2                    # the destination exists now
    assert recover_main([str(tmp_path / 'nothing')]) == 2


def test_commands_published_before_the_recorder_matched_are_recorded(node_process, ros_node,
                                                                      tmp_path):
    """The controllers publish /kcs/rudder_command with history: a recorder whose
    subscription matched after the first commands still records them (the soak once lacked
    a run's first command)."""
    from kcs_interfaces.msg import RudderCommand
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY

    pub = ros_node.create_publisher(RudderCommand, m.TOPIC_RUDDER, QOS_HISTORY)
    for k in range(3):
        cmd = RudderCommand(rudder_angle_rad=0.01 * k, source='pd', step=k)
        cmd.header.stamp = m.seconds_to_stamp(5.588 * k)
        pub.publish(cmd)
    bag = tmp_path / 'late'
    rec = node_process('kcs_recording', 'recorder',
                       params={'output': str(bag), 'topics': ['/kcs/rudder_command']})
    assert wait_recorder(ros_node, lambda st: st['topics'].get(m.TOPIC_RUDDER, {})
                         .get('count') == 3, 60), rec.output()
    assert rec.stop() == 0
    got = [msg for topic, _, _, msg in read_all(bag) if topic == m.TOPIC_RUDDER]
    assert [c.step for c in got] == [0, 1, 2]
    assert [c.rudder_angle_rad for c in got] == [0.0, 0.01, 0.02]


def test_a_late_recorder_counts_the_restarts_in_its_history_as_the_reader_does(
        node_process, ros_node, tmp_path):
    """States published before the recorder started (the publisher's history, with the path
    node's reset to the scenario's start at step 0) and after: the recorder's summary names as
    many restarts as bag_io.read_run finds in the bag. (It counted only a clock going back, the
    reader also a reset at step 0: 2 against 1 for a run with one more reset.)"""
    from kcs_interfaces.msg import ShipState
    from kcs_recording.bag_io import read_run
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY

    pub = ros_node.create_publisher(ShipState, m.TOPIC_STATE, QOS_HISTORY)

    def state(step, t_s, x_m):
        s = ShipState(step=step, x_north_m=x_m)
        s.header.stamp = m.seconds_to_stamp(t_s)
        return s

    # The simulator's first state, re-offered, then reset to another start at step 0.
    for s in [state(0, 0.0, 0.0), state(0, 0.0, 0.0), state(0, 0.0, 500.0), state(1, 5.6, 501.0)]:
        pub.publish(s)
    bag = tmp_path / 'late'
    rec = node_process('kcs_recording', 'recorder',
                       params={'output': str(bag), 'topics': ['/kcs/state']})
    assert recorder_has(ros_node, m.TOPIC_STATE, int(5.6e9), 60), rec.output()
    pub.publish(state(2, 11.2, 502.0))                               # live, after the start
    assert recorder_has(ros_node, m.TOPIC_STATE, int(11.2e9), 60), rec.output()
    assert rec.stop() == 0
    run = read_run(bag)
    assert run.resets == [1] and run.state.step.tolist() == [0, 0, 1, 2], run.state.step
    assert 'the simulation restarted 1 time(s)' in rec.output(), rec.output()


def test_closing_a_recorder_in_process_leaves_the_signal_mask_as_it_was(tmp_path):
    """close() holds SIGINT/SIGTERM off while it finishes the file, then puts the mask back:
    left blocked, it was inherited by every process started afterwards (later node processes
    of the test session could then not be stopped but with SIGKILL)."""
    import signal

    import rclpy

    from kcs_recording.recorder import RecorderNode

    before = signal.pthread_sigmask(signal.SIG_BLOCK, set())
    rclpy.init(args=['--ros-args', '-p', f"output:={tmp_path / 'bag'}"])
    try:
        node = RecorderNode()
        node.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert signal.pthread_sigmask(signal.SIG_BLOCK, set()) == before
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
