"""Node tests of `ros2 run kcs_sim simulator` (headless, lockstep and real time)."""
from __future__ import annotations

import math
import subprocess

import pytest

import roskit
from simkit import ScriptedController

pytestmark = pytest.mark.ros


def _no_nan(states):
    for s in states:
        values = [s.x_north_m, s.y_east_m, s.heading_rad, s.surge_mps, s.sway_mps,
                  s.yaw_rate_radps, s.rudder_angle_rad, s.rudder_command_rad]
        assert all(math.isfinite(v) for v in values), s


def test_lockstep_equals_the_core_integrated_directly(node_process, ros_node):
    from kcs_common.messages import state_nd_from_msg
    from kcs_sim.model import PSI, X, Y, initial_state, step_nd

    rudder = math.radians(15.0)
    ctrl = ScriptedController(ros_node, lambda k: rudder)
    sim = node_process('kcs_sim', 'simulator', params={'initial_heading_rad': 0.3,
                                                       'command_timeout_s': 60.0})
    n = 80
    assert ctrl.wait_steps(ros_node.executor_, n), ctrl.report() + sim.output()
    s = initial_state(psi_rad=0.3)
    for msg in ctrl.states[: n + 1]:
        got = state_nd_from_msg(msg)
        assert msg.controller in ('pd', 'none')
        assert got[X] == pytest.approx(s[X], abs=1e-9)
        assert got[Y] == pytest.approx(s[Y], abs=1e-9)
        assert math.remainder(got[PSI] - s[PSI], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        s = step_nd(s, rudder, 0.3, substeps=3)
    assert [m.step for m in ctrl.states[: n + 1]] == list(range(n + 1))
    assert ctrl.states[n].command_timeouts == 0


def test_nan_command_is_rejected_counted_and_never_published(node_process, ros_node):
    from kcs_sim.constants import RUDDER_LIMIT_RAD

    def rudder(k):
        return float('nan') if k in (2, 3) else math.radians(60.0)

    # Step 2 and 3 get NaN: rejected, then (after the short timeout) the last command is held.
    ctrl = ScriptedController(ros_node, rudder)
    sim = node_process('kcs_sim', 'simulator', params={'command_timeout_s': 1.0})
    assert ctrl.wait_steps(ros_node.executor_, 8), ctrl.report() + sim.output()
    last = ctrl.states[-1]
    assert last.rejected_commands == 2
    assert last.command_timeouts >= 2      # the two NaN steps (a loaded machine may add more)
    _no_nan(ctrl.states)
    # 60 deg is saturated at 35 deg.
    assert ctrl.states[2].rudder_command_rad == pytest.approx(RUDDER_LIMIT_RAD)
    assert max(abs(s.rudder_angle_rad) for s in ctrl.states) <= RUDDER_LIMIT_RAD + 1e-12
    assert 'rejected command' in sim.output()
    assert sim.alive()


@pytest.mark.parametrize('policy, expected_deg', [('hold', 10.0), ('amidships', 0.0)])
def test_silent_controller_trips_the_timeout(node_process, ros_node, policy, expected_deg):
    ctrl = ScriptedController(ros_node, lambda k: math.radians(10.0), answer_until=3)
    sim = node_process('kcs_sim', 'simulator',
                       params={'command_timeout_s': 0.2, 'on_timeout': policy})
    assert ctrl.wait_steps(ros_node.executor_, 6), ctrl.report() + sim.output()
    after = ctrl.states[5]
    assert after.command_timeouts >= 2
    assert after.controller == policy
    assert math.degrees(after.rudder_command_rad) == pytest.approx(expected_deg)
    assert 'no answer from controller' in sim.output()


def test_runtime_controller_swap(node_process, ros_node):
    rudders = {'pd': lambda k: math.radians(10.0), 'ddpg': lambda k: math.radians(-20.0)}
    ctrl = ScriptedController(ros_node, rudders, sources=('pd', 'ddpg'))
    # A long timeout: a loaded machine must not turn a slow answer into a counted miss here.
    sim = node_process('kcs_sim', 'simulator', params={'controller': 'pd',
                                                       'command_timeout_s': 60.0})
    assert ctrl.wait_steps(ros_node.executor_, 3), ctrl.report() + sim.output()
    assert ctrl.states[3].controller == 'pd'
    assert math.degrees(ctrl.states[3].rudder_command_rad) == pytest.approx(10.0)
    res = roskit.ros2('param', 'set', '/simulator', 'controller', 'ddpg')
    assert res.returncode == 0, res.stderr
    n = len(ctrl.states)
    assert ctrl.wait_steps(ros_node.executor_, ctrl.states[-1].step + 5), \
        ctrl.report() + sim.output()
    tail = ctrl.states[n + 2:]
    assert tail and all(s.controller == 'ddpg' for s in tail)
    assert math.degrees(tail[-1].rudder_command_rad) == pytest.approx(-20.0)
    assert tail[-1].command_timeouts == 0


def test_reset_service_restarts_the_run(node_process, ros_node):
    from kcs_interfaces.srv import Reset

    ctrl = ScriptedController(ros_node, lambda k: 0.0)
    sim = node_process('kcs_sim', 'simulator')
    assert ctrl.wait_steps(ros_node.executor_, 5), ctrl.report() + sim.output()
    client = ros_node.create_client(Reset, '/simulator/reset')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(Reset.Request(x_north_m=1000.0, y_east_m=-500.0,
                                             heading_rad=1.0, surge_mps=0.0))
    assert roskit.wait_until(future.done, 10, executor=ros_node.executor_)
    assert future.result().success
    assert roskit.wait_until(
        lambda: any(s.step == 0 and s.x_north_m == pytest.approx(1000.0)
                    for s in ctrl.states[6:]), 10, executor=ros_node.executor_)
    # A step or two on: the reset run goes on (with rclpy's signal handlers, a Ctrl-C on the
    # log line of step 0 -> 1 once printed 'Failed to publish log message to rosout'; run_node
    # no longer installs them, tests/nodes/test_interrupt.py checks that race itself).
    zero = next(i for i in range(6, len(ctrl.states)) if ctrl.states[i].step == 0)
    assert roskit.wait_until(lambda: any(s.step >= 2 for s in ctrl.states[zero:]), 10,
                             executor=ros_node.executor_), ctrl.report() + sim.output()
    # Ctrl-C: exit 0, the last line (the step count run_scenario reads), and no rcl error
    # after it (a /rosout publisher whose context a signal had shut down) nor a traceback
    # (rclpy's take of a message, interrupted by such a shutdown).
    assert sim.stop() == 0, sim.output()
    assert 'simulator stopped at step' in sim.output(), sim.output()
    assert 'Failed to publish' not in sim.output() and 'Traceback' not in sim.output(), \
        sim.output()


def test_odometry_is_enu(node_process, ros_node):
    from nav_msgs.msg import Odometry
    from kcs_common.messages import TOPIC_ODOM
    from kcs_common.node_utils import QOS_STREAM

    odom = roskit.Collector(ros_node, Odometry, TOPIC_ODOM, QOS_STREAM)
    ctrl = ScriptedController(ros_node, lambda k: 0.0)
    # Heading east (psi = pi/2 in NED) from the origin: ENU x grows, yaw_enu = 0.
    sim = node_process('kcs_sim', 'simulator', params={'initial_heading_rad': math.pi / 2})
    # Compare the odometry of step 5 with its ShipState (same stamp), not "the sixth odometry
    # message": until it has a first answer the simulator re-offers step 0 (and its odometry)
    # every 0.5 s, so a count of messages says nothing of steps.
    assert ctrl.wait_steps(ros_node.executor_, 5), ctrl.report() + sim.output()
    state = next(s for s in ctrl.states if s.step == 5)

    def odom_of_step_5():
        return next((o for o in odom.messages if o.header.stamp == state.header.stamp), None)

    assert roskit.wait_until(lambda: odom_of_step_5() is not None, 30,
                             executor=ros_node.executor_), \
        f'no odometry stamped as step 5 among {len(odom)} messages\n' + sim.output()
    last = odom_of_step_5()
    assert last.header.frame_id == 'map' and last.child_frame_id == 'base_link'
    # ENU x is NED east, ENU y is NED north.
    assert last.pose.pose.position.x == pytest.approx(state.y_east_m, abs=1e-6)
    assert last.pose.pose.position.y == pytest.approx(state.x_north_m, abs=1e-6)
    assert last.pose.pose.position.x > 100.0
    assert abs(last.pose.pose.position.y) < 1.0
    yaw = 2 * math.atan2(last.pose.pose.orientation.z, last.pose.pose.orientation.w)
    assert yaw == pytest.approx(0.0, abs=1e-3)


def test_invalid_startup_parameter_names_it(node_process):
    sim = node_process('kcs_sim', 'simulator', params={'command_timeout_s': -1.0})
    assert sim.wait_exit(30) == 2
    assert "invalid parameter 'command_timeout_s'" in sim.output()


def _heading_hold_north(ctrl):
    """Rudder of a scripted heading-hold (north) controller for the latest state of ``ctrl``."""
    from kcs_common.angles import ssa
    from kcs_sim.constants import TIME_SCALE_S

    s = ctrl.states[-1]
    return -2.5 * ssa(s.heading_rad) - 4.0 * s.yaw_rate_radps * TIME_SCALE_S


@pytest.mark.parametrize('from_deg, east_sign', [(270.0, +1.0), (90.0, -1.0)])
def test_wind_makes_the_ship_drift_the_way_it_blows(node_process, ros_node, from_deg,
                                                    east_sign):
    """A westerly (from 270 deg) pushes a north-going ship east; an easterly pushes it west."""
    # In calm water this controller keeps y_east = 0 exactly (a symmetric start at psi = 0).
    ctrl = ScriptedController(ros_node, lambda k: _heading_hold_north(ctrl))
    sim = node_process('kcs_sim', 'simulator', params={'require_wind': True})
    wind = node_process('kcs_sim', 'wind', params={'speed_mps': 30.0,
                                                   'from_direction_deg': from_deg,
                                                   'use_sim_time': True})
    assert ctrl.wait_steps(ros_node.executor_, 60), ctrl.report() + sim.output() + wind.output()
    states = ctrl.states[:61]
    assert all(s.wind_speed_mps == pytest.approx(30.0) for s in states[1:])
    assert states[-1].x_north_m > 10 * 230.0          # it kept going north
    drift_east_m = states[-1].y_east_m
    assert east_sign * drift_east_m > 5.0, drift_east_m   # downwind, metres


def test_realtime_mode_applies_the_latest_command_at_the_speed_up(node_process, ros_node):
    """Real time at 100x: steps of 5.59 s come every ~56 ms of wall time, with the command."""
    import time

    ctrl = ScriptedController(ros_node, lambda k: math.radians(-12.0))
    sim = node_process('kcs_sim', 'simulator', params={'mode': 'realtime', 'speed_up': 100.0,
                                                       'command_timeout_s': 30.0})
    assert ctrl.wait_steps(ros_node.executor_, 5), ctrl.report() + sim.output()
    wall0, step0 = time.monotonic(), ctrl.states[-1].step
    assert ctrl.wait_steps(ros_node.executor_, step0 + 20), ctrl.report() + sim.output()
    wall = time.monotonic() - wall0
    steps = ctrl.states[-1].step - step0
    from kcs_sim.simulator_node import STEP_PERIOD_S

    sim_s = steps * STEP_PERIOD_S
    # The pace is a wall timer's (step_period_s / speed_up): a figure of the machine, printed,
    # not a bound (a loaded machine runs slower than asked).
    print(f'\nreal time at 100x: {steps} steps in {wall:.2f} s wall, '
          f'real-time factor {sim_s / wall:.1f}')
    tail = ctrl.states[-5:]
    assert all(s.controller == 'pd' for s in tail)
    assert all(math.degrees(s.rudder_command_rad) == pytest.approx(-12.0) for s in tail)
    assert tail[-1].rudder_angle_rad < 0.0


def test_simulator_holds_step_zero_until_the_listeners_are_there(node_process, ros_node):
    from kcs_interfaces.msg import ShipState
    from kcs_common.messages import TOPIC_STATE
    from kcs_common.node_utils import QOS_HISTORY

    ctrl = ScriptedController(ros_node, lambda k: 0.0)
    sim = node_process('kcs_sim', 'simulator', params={'wait_for_subscribers': 2,
                                                       'start_wait_report_s': 0.5})
    assert roskit.wait_until(lambda: len(ctrl.states) > 0, 30, executor=ros_node.executor_), \
        sim.output()
    # The simulator re-offers step 0 while it waits: several offers, and no step taken.
    assert roskit.wait_until(lambda: ctrl.received >= 4, 30, executor=ros_node.executor_), \
        sim.output()
    assert all(s.step == 0 for s in ctrl.states)      # one listener of two: no step taken
    # ... and says why in its log.
    assert roskit.wait_until(lambda: '1 of 2 listeners on /kcs/state' in sim.output(), 30,
                             executor=ros_node.executor_), sim.output()
    # The second listener takes the state with its history: the simulator counts its own side
    # of the DDS match, and a volatile reader may drop what came before its side matched.
    late = roskit.Collector(ros_node, ShipState, TOPIC_STATE, QOS_HISTORY)
    assert ctrl.wait_steps(ros_node.executor_, 5), ctrl.report() + sim.output()
    # The simulator's side of the match (its count of 2) may complete before ours: on a busy
    # machine the history can reach this reader after the controller has seen step 5.
    assert roskit.wait_until(lambda: len(late) > 0, 30, executor=ros_node.executor_), \
        ctrl.report() + sim.output()
    assert late.messages[0].step == 0   # the late listener got the start


def test_a_start_that_waits_says_what_for(node_process, ros_node):
    """Step 0 held for wind and a controller, neither there: the log names both, with the
    DDS matches, so that a start that never comes is not a silent hang."""
    sim = node_process('kcs_sim', 'simulator', params={'require_wind': True,
                                                       'start_wait_report_s': 0.5})
    assert roskit.wait_until(lambda: 'still at step 0' in sim.output(), 30,
                             executor=ros_node.executor_), sim.output()
    out = sim.output()
    assert 'a first message on /kcs/wind (matched publishers: 0; require_wind)' in out, out
    assert "a first command from 'pd' on /kcs/rudder_command (matched publishers: 0)" in out, out
    assert 'listeners on' not in out, out     # wait_for_subscribers is 0: not waited for


def test_step_zero_waits_for_every_source_named(node_process, ros_node):
    """wait_for_sources 'pd,ddpg' (a swap run): PD answering alone does not start the run, and
    the log says whom it waits for; once DDPG answers state 0 too, the run goes on (under PD)."""
    pd = ScriptedController(ros_node, lambda k: 0.0)
    sim = node_process('kcs_sim', 'simulator', params={'wait_for_sources': 'pd, ddpg',
                                                       'start_wait_report_s': 0.5})
    assert roskit.wait_until(lambda: "an answer to state 0 from 'ddpg' on /kcs/rudder_command "
                             '(wait_for_sources)' in sim.output(), 30,
                             executor=ros_node.executor_), pd.report() + sim.output()
    assert pd.states and all(s.step == 0 for s in pd.states), pd.report()
    ScriptedController(ros_node, lambda k: 0.1, sources=('ddpg',))
    assert pd.wait_steps(ros_node.executor_, 5), pd.report() + sim.output()
    assert {s.controller for s in pd.states[1:]} == {'pd'}


def test_a_scheduled_swap_obeys_the_new_source_from_its_step(node_process, ros_node):
    """swap_to ddpg, swap_at_step 5: the commands of steps 0..4 are PD's, from step 5 on
    DDPG's (state k + 1 names the source applied at step k), the log says so, and the
    `controller` parameter then says 'ddpg' (the swap goes through it); a ~/reset sets it back
    to 'pd', and the swap comes again at step 5. A controller set by hand after the swap
    survives a reset: the run starts again under it, and the swap comes again at step 5."""
    from kcs_interfaces.srv import Reset
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    both = ScriptedController(ros_node, {'pd': lambda k: 0.0, 'ddpg': lambda k: 0.1,
                                         'manual': lambda k: -0.1},
                              sources=('pd', 'ddpg', 'manual'))
    sim = node_process('kcs_sim', 'simulator', params={'swap_to': 'ddpg', 'swap_at_step': 5})
    assert both.wait_steps(ros_node.executor_, 9), both.report() + sim.output()
    applied = {s.step: (s.controller, round(s.rudder_command_rad, 6)) for s in both.states}
    assert [applied[k] for k in range(1, 10)] == [('pd', 0.0)] * 5 + [('ddpg', 0.1)] * 4, \
        applied
    assert roskit.wait_until(lambda: "now obeying controller 'ddpg' (from step 5)"
                             in sim.output(), 30, executor=ros_node.executor_), sim.output()
    res = roskit.ros2('param', 'get', '/simulator', 'controller')
    assert 'ddpg' in res.stdout, (res.stdout, res.stderr)
    reset = ros_node.create_client(Reset, '/simulator/reset')
    assert reset.wait_for_service(timeout_sec=30.0)

    def call(client, request):
        future = client.call_async(request)
        assert roskit.wait_until(future.done, 30, executor=ros_node.executor_), client.srv_name
        return future.result()

    def steps_1_to_9_after_a_reset():
        """~/reset, then (controller, rudder) applied at steps 1..9 of the run it starts."""
        n = len(both.states)
        result = call(reset, Reset.Request(x_north_m=0.0, y_east_m=0.0, heading_rad=0.0,
                                           surge_mps=0.0))
        assert result.success, result.message

        def since_reset():   # the states from the reset's step 0 on (a step or two before it)
            zero = next((i for i in range(n, len(both.states)) if both.states[i].step == 0),
                        None)
            return [] if zero is None else both.states[zero:]

        assert roskit.wait_until(lambda: any(st.step >= 9 for st in since_reset()), 30,
                                 executor=ros_node.executor_), both.report() + sim.output()
        again = {st.step: (st.controller, round(st.rudder_command_rad, 6))
                 for st in since_reset()}
        return [again[k] for k in range(1, 10)]

    # ~/reset starts the run again as it started: PD steers, and the swap comes again at 5.
    assert steps_1_to_9_after_a_reset() == [('pd', 0.0)] * 5 + [('ddpg', 0.1)] * 4
    assert "reset: controller back to 'pd'" in sim.output(), sim.output()
    # Set by hand after that swap, 'manual' is what the next run starts under.
    set_params = ros_node.create_client(SetParameters, '/simulator/set_parameters')
    assert set_params.wait_for_service(timeout_sec=30.0)
    hand = call(set_params, SetParameters.Request(
        parameters=[Parameter('controller', value='manual').to_parameter_msg()])).results[0]
    assert hand.successful, hand.reason
    assert steps_1_to_9_after_a_reset() == [('manual', -0.1)] * 5 + [('ddpg', 0.1)] * 4
    assert sim.output().count('reset: controller back to') == 1, sim.output()


def test_the_path_end_is_the_steering_controllers_after_a_scheduled_swap(node_process,
                                                                          ros_node):
    """A swap run holds at the path end like any other (no finished_topic: the status of the
    controller that steered the step; at_path_end hold). Swap to DDPG at step 5: PD-ILOS says
    'finished' at step 4, but that status arrives after state 5 (the swap made): the run
    ends there, as PD-ILOS steered step 4, and not at DDPG's 'finished' at step 8 (it did,
    when the simulator asked who steers now)."""
    both = ScriptedController(ros_node, {'pd': lambda k: 0.0, 'ddpg': lambda k: 0.1},
                              sources=('pd', 'ddpg'), finished_at={'pd': 4, 'ddpg': 8},
                              status_late=('pd',))
    sim = node_process('kcs_sim', 'simulator', params={'swap_to': 'ddpg', 'swap_at_step': 5})
    assert roskit.wait_until(lambda: 'path finished at step' in sim.output(), 30,
                             executor=ros_node.executor_), both.report() + sim.output()
    assert 'path finished at step 4' in sim.output() and 'at_path_end=hold' in sim.output(), \
        sim.output()
    # Held where the late status found it (step 5, or later if commands came first): no state
    # comes after the last one seen once the log said so.
    roskit.wait_until(lambda: False, 0.5, executor=ros_node.executor_)
    last = max(st.step for st in both.states)
    roskit.wait_until(lambda: False, 1.0, executor=ros_node.executor_)
    assert max(st.step for st in both.states) == last, both.report()


def test_a_run_halted_by_max_steps_runs_on_when_it_is_raised(node_process, ros_node):
    """max_steps 3 halts a lockstep run at step 3; `ros2 param set ... max_steps 6` lets it
    run on to step 6 (a pause at a step), and the log says both."""
    ctrl = ScriptedController(ros_node, lambda k: 0.0)
    sim = node_process('kcs_sim', 'simulator', params={'max_steps': 3})
    assert ctrl.wait_steps(ros_node.executor_, 3), ctrl.report() + sim.output()
    assert roskit.wait_until(lambda: 'max_steps=3 reached' in sim.output(), 30,
                             executor=ros_node.executor_), sim.output()
    assert max(st.step for st in ctrl.states) == 3
    # roskit.ros2 asks again on 'Node not found': a fresh CLI process that had not yet
    # discovered the simulator on a loaded machine failed this test once.
    res = roskit.ros2('param', 'set', '/simulator', 'max_steps', '6')
    assert res.returncode == 0, (res.stdout, res.stderr)
    assert ctrl.wait_steps(ros_node.executor_, 6), ctrl.report() + sim.output()
    assert roskit.wait_until(lambda: 'max_steps=6 reached' in sim.output(), 30,
                             executor=ros_node.executor_), sim.output()
    assert 'running again' in sim.output() and max(st.step for st in ctrl.states) == 6


@pytest.mark.parametrize('params', [{'swap_to': 'ddpg'}, {'swap_at_step': 5},
                                    {'swap_to': 'pd,ddpg', 'swap_at_step': 5}])
def test_a_half_or_bad_scheduled_swap_is_refused_at_start(params):
    args = [a for name, value in params.items() for a in ('-p', f'{name}:={value}')]
    res = subprocess.run([roskit.ros2_command(), 'run', 'kcs_sim', 'simulator', '--ros-args',
                          *args], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert "invalid parameter" in res.stderr and 'swap_to' in res.stderr, res.stderr


@pytest.mark.parametrize('bad', ['pd,,ddpg', 'ddpg,'])
def test_a_bad_source_list_is_refused_at_start(bad):
    res = subprocess.run([roskit.ros2_command(), 'run', 'kcs_sim', 'simulator', '--ros-args',
                          '-p', f'wait_for_sources:={bad}'], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2, res.stderr
    assert "invalid parameter 'wait_for_sources'" in res.stderr and 'an empty name' in res.stderr


def test_arguments_rcl_cannot_parse_are_refused_without_a_traceback():
    res = subprocess.run([roskit.ros2_command(), 'run', 'kcs_sim', 'simulator', '--ros-args',
                          '-p', 'wait_for_sources:=,pd'], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2, res.stderr
    assert '[ERROR] invalid command-line arguments' in res.stderr, res.stderr
    assert "'-p wait_for_sources:=,pd'" in res.stderr and 'Traceback' not in res.stderr


def test_at_path_end_is_validated_at_start():
    res = subprocess.run([roskit.ros2_command(), 'run', 'kcs_sim', 'simulator', '--ros-args',
                          '-p', 'at_path_end:=sail'], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2, res.stderr
    assert "invalid parameter 'at_path_end'" in res.stderr
    assert "['hold', 'stop', 'continue']" in res.stderr
