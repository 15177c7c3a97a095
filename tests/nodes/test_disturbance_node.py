"""`ros2 run kcs_sim disturbance` with the simulator: the same trajectory as the core and the
in-process runner in lockstep with wind, gusts and current on; bad seas refused."""
from __future__ import annotations

import math

import numpy as np
import pytest

import roskit
from simkit import ScriptedController

pytestmark = pytest.mark.ros

SEA_PARAMS = {'wind_model': 'blendermann', 'speed_mps': 17.0, 'from_direction_deg': 60.0,
              'gust_model': 'gauss_markov', 'gust_std_mps': 2.5, 'gust_time_constant_s': 40.0,
              'direction_std_deg': 5.0, 'seed': 7, 'current_speed_mps': 0.8,
              'current_to_deg': 200.0, 'tidal_amplitude_mps': 0.4, 'tidal_period_s': 1800.0,
              'tidal_phase_deg': 30.0, 'propeller_rps': 1.5}


def _rudder(k: int) -> float:
    return math.radians(20.0 if (k // 25) % 2 == 0 else -10.0)


class _Scripted:
    """The same scripted rudder as an in-process controller (reset / act / finished)."""

    name = 'scripted'
    finished = False

    def reset(self, waypoints_L, state):
        self.k = 0

    def act(self, state, dt_nd):
        self.k += 1
        return _rudder(self.k - 1)


def _sea():
    from kcs_sim.disturbance_node import PARAMS
    from kcs_sim.sea import sea_from_parameters

    p = {spec.name: spec.default for spec in PARAMS}
    p.update(SEA_PARAMS)
    return sea_from_parameters(p)


def test_node_core_and_runner_give_the_same_trajectory_in_a_rough_sea(node_process, ros_node):
    from kcs_guidance.paths import Scenario
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c
    from kcs_common.messages import state_nd_from_msg
    from kcs_sim.model import initial_state
    from kcs_sim.simulator_core import SimulatorCore

    sea = _sea()
    u0 = sea.steady_u_nd
    ctrl = ScriptedController(ros_node, _rudder)
    sim = node_process('kcs_sim', 'simulator', params={
        'require_sea_state': True, 'command_timeout_s': 60.0,
        'initial_surge_mps': u0 * c.U_DES_MPS})
    dist = node_process('kcs_sim', 'disturbance', params=dict(SEA_PARAMS, use_sim_time=True))
    n = 120
    assert ctrl.wait_steps(ros_node.executor_, n, 240.0), \
        ctrl.report() + sim.output() + dist.output()
    seq = ctrl.states[:n + 1]
    assert [s.step for s in seq] == list(range(n + 1))
    # the core, stepped directly with the same sea
    core = SimulatorCore()
    core.reset(initial_state(u_nd=u0))
    core.set_sea(sea)
    core_track = [core.state_nd.copy()]
    for k in range(n):
        core.submit_command('pd', _rudder(k), k)
        core.advance()
        core_track.append(core.state_nd.copy())
    # the in-process runner with the same sea and the scripted rudder
    sc = Scenario(name='open_sea', waypoints_L=np.array([[200.0, 0.0]]), start_u_nd=u0)
    ref = run_closed_loop(sc, _Scripted(), max_time_nd=0.3 * n, sea=sea)
    assert len(ref.states_nd) == n + 1
    for k, msg in enumerate(seq):
        got = state_nd_from_msg(msg)
        for track in (core_track[k], ref.states_nd[k]):
            assert got[3] == pytest.approx(track[3], abs=1e-9)
            assert got[4] == pytest.approx(track[4], abs=1e-9)
        assert all(math.isfinite(v) for v in (msg.wind_speed_mps, msg.current_speed_mps))
    # it was a rough sea: gusts varied the wind, the tide the current
    assert len({round(s.wind_speed_mps, 6) for s in seq[1:]}) > 50
    assert np.ptp([s.current_speed_mps for s in seq[1:]]) > 0.05
    calm = run_closed_loop(sc, _Scripted(), max_time_nd=0.3 * n)
    assert np.max(np.abs(calm.states_nd[:, 3:5] - ref.states_nd[:, 3:5])) > 0.5


@pytest.mark.parametrize('params, field', [
    ({'speed_mps': -3.0}, 'wind.speed_mps'),
    ({'current_speed_mps': float('nan')}, "'current_speed_mps': must be finite"),
    ({'gust_model': 'gauss_markov'}, 'wind'),
    ({'propeller_rps': 9.0}, 'propeller_rps'),
    ({'sea_state': 'bft13'}, 'sea_state'),
    ({'wind_model': 'isherwood'}, 'wind_model'),
])
def test_bad_start_parameters_exit_2_naming_the_field(node_process, params, field):
    dist = node_process('kcs_sim', 'disturbance', params=params)
    assert dist.wait_exit(30) == 2
    assert field in dist.output()


def _param_set(name: str, value: str):
    """`ros2 param set /disturbance NAME VALUE` (asked again while 'Node not found')."""
    return roskit.ros2('param', 'set', '/disturbance', name, value)


def test_run_time_changes_are_validated_and_applied(node_process, ros_node):
    from kcs_interfaces.msg import Current, SeaState
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_LATCHED

    seas = roskit.Collector(ros_node, SeaState, m.TOPIC_SEA_STATE, QOS_LATCHED)
    currents = roskit.Collector(ros_node, Current, m.TOPIC_CURRENT, QOS_LATCHED)
    dist = node_process('kcs_sim', 'disturbance', params={'sea_state': 'bft6_c05'})
    assert roskit.wait_until(lambda: seas.last is not None, 30, executor=ros_node.executor_), \
        dist.output()
    assert seas.last.name == 'bft6_c05' and seas.last.wind_model == 'blendermann'
    bad = _param_set('sea_state', 'hurricane')
    assert bad.returncode != 0 and "unknown sea state 'hurricane'" in bad.stderr
    assert _param_set('sea_state', '').returncode == 0            # the parameters now
    bad = _param_set('current_speed_mps', '-0.5')
    assert bad.returncode != 0 and 'current.speed_mps' in bad.stderr
    ok = _param_set('current_speed_mps', '1.2')
    assert ok.returncode == 0, ok.stderr
    assert roskit.wait_until(lambda: seas.last.current_speed_mps == 1.2, 30,
                             executor=ros_node.executor_)
    assert roskit.wait_until(lambda: currents.last is not None
                             and currents.last.speed_mps == pytest.approx(1.2), 30,
                             executor=ros_node.executor_)
    assert all(math.isfinite(s.speed_mps) for s in currents.messages)


def test_simulator_refuses_a_bad_sea_state_message_and_keeps_going(node_process, ros_node):
    from kcs_interfaces.msg import SeaState
    from kcs_common import messages as m
    from kcs_sim import sea_messages
    from kcs_common.node_utils import QOS_LATCHED
    from kcs_sim.sea import SeaState as Sea

    ctrl = ScriptedController(ros_node, lambda k: 0.1)
    pub = ros_node.create_publisher(SeaState, m.TOPIC_SEA_STATE, QOS_LATCHED)
    msg = sea_messages.sea_state_msg(Sea(current={'speed_mps': 0.5}))
    msg.current_speed_mps = float('nan')
    pub.publish(msg)
    sim = node_process('kcs_sim', 'simulator', params={'command_timeout_s': 60.0})
    assert ctrl.wait_steps(ros_node.executor_, 20), ctrl.report() + sim.output()
    assert roskit.wait_until(lambda: 'rejected sea state' in sim.output(), 30)
    assert 'current.speed_mps' in sim.output()
    assert all(s.current_speed_mps == 0.0 and math.isfinite(s.x_north_m)
               for s in ctrl.states)
