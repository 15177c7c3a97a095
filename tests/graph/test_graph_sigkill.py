"""A recorder SIGKILLed during a real-time run of the whole graph keeps all but its last second.

The graph as processes (recorder, path, ILOS, PD, simulator) on the ellipse at 20x real time
(a state every 0.28 s of wall time). Once this test received state KILL_AFTER_STEP and the
recorder's file on disk holds it (the recorder flushes its chunks every FLUSH_PERIOD_S by
itself), the recorder is killed with SIGKILL while the run goes on. The bag is then
unfinished: the project's reader refuses it and says how to recover; `recover` keeps its
complete chunks; the recovered bag must hold, as one gap-free prefix 0..K, every state up to
KILL_AFTER_STEP, and no state the simulator did not publish. What the kill cost (the states
published after the last one kept) is printed: a figure of the machine, not a bound.
"""
from __future__ import annotations

import signal
import time

import pytest

import roskit
from bagkit import steps_on_disk, wait_on_disk

pytestmark = pytest.mark.ros

SPEED_UP = 20
KILL_AFTER_STEP = 30      # about 8 s of wall time at 20x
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
    # busy core), and the bag's state 0 then looked like one never published.
    received = []
    ros_node.create_subscription(ShipState, m.TOPIC_STATE,
                                 lambda s: received.append((time.monotonic(), s.step)),
                                 QOS_HISTORY)
    bag = tmp_path / 'killed'
    rec, others = _start_graph(node_process, bag)
    ex = ros_node.executor_
    started = roskit.wait_until(lambda: any(k >= 1 for _, k in received), 240, executor=ex)
    assert started, '\n'.join(p.output()[-800:] for p in [rec] + others)
    assert roskit.wait_until(lambda: any(k >= KILL_AFTER_STEP for _, k in received), 240,
                             executor=ex), received[-3:]
    assert wait_on_disk(bag, KILL_AFTER_STEP), (steps_on_disk(bag)[-3:], rec.output())
    killed_at = time.monotonic()
    rec._signal_group(signal.SIGKILL)
    assert rec.wait_exit(10) is not None
    truth = list(range(KILL_AFTER_STEP + 1))    # on disk before the kill

    with pytest.raises(BagError, match='recover'):
        open_bag(bag)                              # unfinished: the reader says what to do
    assert recover_main([str(bag)]) == 0
    recovered = tmp_path / 'killed_recovered'
    steps = read_run(recovered).state.step.tolist()
    # The run goes on: the test hears every state the recorder had (the simulator's truth).
    roskit.wait_until(lambda: any(k >= steps[-1] for _, k in received), 60, executor=ex)
    for proc in others:
        proc.stop()
    published = {k for _, k in received}
    assert steps == list(range(len(steps))), steps                # one gap-free prefix
    assert set(truth) <= set(steps), (max(truth), len(steps))
    assert set(steps) <= published
    last_kept_at = max(t for t, k in received if k == steps[-1])
    print(f'\n{SPEED_UP}x real time, recorder SIGKILLed once state {KILL_AFTER_STEP} was on '
          f'disk: states received by the test {len(published)} (last step {max(published)}), '
          f'recovered 0..{steps[-1]}, lost {max(published) - steps[-1]} state(s); the last '
          f'state kept was received {killed_at - last_kept_at:.2f} s before the kill')
    # Other readers open the recovered bag too.
    with AnyReader([recovered]) as reader:
        assert sum(1 for c in reader.connections if c.topic == m.TOPIC_STATE) == 1
    with open(next(recovered.glob('*.mcap')), 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > len(steps)
