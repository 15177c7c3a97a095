"""A recorder SIGKILLed during a real-time run of the whole graph keeps all but its last second.

The graph as processes (recorder, path, ILOS, PD, simulator) on the ellipse at 20x real time
(a state every 0.28 s of wall time). Ten seconds of wall time after the run's first step, the
recorder is killed with SIGKILL. The bag is then unfinished: the project's reader refuses it
and says how to recover; `recover` keeps its complete chunks; the recovered bag must hold, as
one gap-free prefix 0..K, every state that this test itself received from /kcs/state up to
LOSS_S of wall time before the kill (the ground truth: what the simulator published and
DDS delivered in that time), and no state the simulator did not publish.

Tolerance LOSS_S = 1.5 s of wall time (about 5 states at 20x): the recorder writes its pending
chunk to disk every FLUSH_PERIOD_S = 0.5 s (steady clock), so a kill loses at most the last
0.5 s plus the chunk being written; the rest is for a recorder process that a loaded 2-core
machine schedules late (the same bound as test_recorder.py's 100 Hz stream test). The loss
measured is printed.
"""
from __future__ import annotations

import signal
import time

import pytest

import roskit

pytestmark = pytest.mark.ros

SPEED_UP = 20
RUN_BEFORE_KILL_S = 10.0
LOSS_S = 1.5
SCENARIO = 'ellipse_calm'


def _start_graph(node_process, bag):
    from kcs_guidance.paths import load_scenario
    from kcs_sim import constants as c

    sc = load_scenario(SCENARIO)
    start = {'initial_x_north_m': sc.start_x_L * c.L_M, 'initial_y_east_m': sc.start_y_L * c.L_M,
             'initial_heading_rad': sc.start_psi_rad}
    rec = node_process('kcs_recording', 'recorder', params={'output': str(bag)})
    others = [node_process('kcs_guidance', 'path', params={'scenario': SCENARIO,
                                                           'set_start': False}),
              node_process('kcs_guidance', 'ilos', params={'use_sim_time': True}),
              node_process('kcs_guidance', 'pd_controller', params={'use_sim_time': True}),
              # Step 0 waits for the recorder, ILOS, PD and this test's subscriber.
              node_process('kcs_sim', 'simulator',
                           params=dict(start, mode='realtime', speed_up=SPEED_UP,
                                       wait_for_subscribers=4))]
    return rec, others


def test_recorder_sigkilled_in_a_realtime_graph_keeps_all_but_the_last_second(
        node_process, ros_node, tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from kcs_interfaces.msg import ShipState
    from kcs_recording.bag_io import BagError, open_bag, read_run
    from kcs_recording.recover import main as recover_main
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY

    # (monotonic receipt time, step). With the state's history (transient local), as the
    # recorder subscribes: a subscriber whose side of the DDS match completed after step 0 was
    # sent still gets it. A volatile one missed state 0 once under load (2 test processes and a
    # busy core, 2026-12-21), and the bag's state 0 then looked like one never published.
    received = []
    ros_node.create_subscription(ShipState, m.TOPIC_STATE,
                                 lambda s: received.append((time.monotonic(), s.step)),
                                 QOS_HISTORY)
    bag = tmp_path / 'killed'
    rec, others = _start_graph(node_process, bag)
    ex = ros_node.executor_
    started = roskit.wait_until(lambda: any(k >= 1 for _, k in received), 240, executor=ex)
    assert started, '\n'.join(p.output()[-800:] for p in [rec] + others)
    t0 = next(t for t, k in received if k >= 1)
    roskit.wait_until(lambda: time.monotonic() >= t0 + RUN_BEFORE_KILL_S, 2 * RUN_BEFORE_KILL_S,
                      executor=ex)           # the run goes on, the test collecting its states
    killed_at = time.monotonic()
    rec._signal_group(signal.SIGKILL)
    assert rec.wait_exit(10) is not None
    for proc in others:
        proc.stop()
    published = {k for _, k in received}
    truth = sorted({k for t, k in received if t <= killed_at - LOSS_S})
    assert truth and max(truth) >= 10, (truth, received[-3:])   # the run was under way

    with pytest.raises(BagError, match='recover'):
        open_bag(bag)                              # unfinished: the reader says what to do
    assert recover_main([str(bag)]) == 0
    recovered = tmp_path / 'killed_recovered'
    steps = read_run(recovered).state.step.tolist()
    assert steps == list(range(len(steps))), steps                # one gap-free prefix
    assert set(truth) <= set(steps), (max(truth), len(steps))
    assert set(steps) <= published
    last_kept_at = max(t for t, k in received if k == steps[-1])
    print(f'\n{SPEED_UP}x real time, recorder SIGKILLed {RUN_BEFORE_KILL_S:g} s after step 1: '
          f'states received by the test {len(published)} (last step {max(published)}), '
          f'recovered 0..{steps[-1]}, lost {max(published) - steps[-1]} state(s); the last '
          f'state kept was received {killed_at - last_kept_at:.2f} s before the kill '
          f'(tolerance {LOSS_S} s)')
    # Other readers open the recovered bag too.
    with AnyReader([recovered]) as reader:
        assert sum(1 for c in reader.connections if c.topic == m.TOPIC_STATE) == 1
    with open(next(recovered.glob('*.mcap')), 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > len(steps)
