"""`ros2 param set` on every parameter of every node: a read-only parameter is
refused with rclpy's read-only reason; a changeable one refuses an invalid value naming the
problem and changing nothing, and a valid value changes the node's behaviour accordingly.

The parameters come from the nodes' own ``PARAMS`` lists (kcs_common.node_utils.ParamSpec), so
a new parameter cannot be forgotten: every changeable one needs a behavioural check in
``CASES`` (test_every_changeable_parameter_has_a_behaviour_check), every module that declares
parameters must be in ``NODES``. The behaviour is checked in process (node objects, their
callbacks called directly: nothing waits on DDS); the service path (`ros2 param set`) is checked
on each node running as a process (test_param_services_of_a_running_node).
"""
from __future__ import annotations

import importlib
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Optional

import pytest

import roskit

pytestmark = pytest.mark.ros

SRC = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src'

#: node name -> (module, class, package, executable)
NODES = {
    'simulator': ('kcs_sim.simulator_node', 'SimulatorNode', 'kcs_sim', 'simulator'),
    'wind': ('kcs_sim.wind_node', 'WindNode', 'kcs_sim', 'wind'),
    'disturbance': ('kcs_sim.disturbance_node', 'DisturbanceNode', 'kcs_sim', 'disturbance'),
    'path': ('kcs_guidance.path_node', 'PathNode', 'kcs_guidance', 'path'),
    'ilos': ('kcs_guidance.ilos_node', 'ILOSNode', 'kcs_guidance', 'ilos'),
    'pd_controller': ('kcs_guidance.pd_node', 'PDNode', 'kcs_guidance', 'pd_controller'),
    'agent': ('kcs_drl_agent.agent_node', 'AgentNode', 'kcs_drl_agent', 'agent'),
    'nmpc': ('kcs_nmpc.nmpc_node', 'NMPCNode', 'kcs_nmpc', 'nmpc'),
    'recorder': ('kcs_recording.recorder', 'RecorderNode', 'kcs_recording', 'recorder'),
    'replay': ('kcs_recording.replay', 'ReplayNode', 'kcs_recording', 'replay'),
    'foxglove_bridge': ('kcs_foxglove.foxglove_bridge', 'FoxgloveBridge', 'kcs_foxglove',
                        'foxglove_bridge'),
}


def specs_of(node: str) -> list:
    return list(importlib.import_module(NODES[node][0]).PARAMS)


def base_params(node: str, tmp_path: Path) -> dict:
    """What a node needs to start at all (an output folder, a bag, a free port)."""
    if node == 'recorder':
        return {'output': str(tmp_path / 'bag')}
    if node == 'replay':
        from bagkit import state_bag
        bag = tmp_path / 'replayed'
        if not bag.exists():
            state_bag(bag)
        return {'bag': str(bag), 'start_delay_s': 3600.0}   # stays up, serving parameters
    if node == 'foxglove_bridge':
        return {'port': 0}
    if node == 'path':
        return {'set_start': False}
    return {}


# --- behaviour probes ------------------------------------------------------------------------
def _sim_answer(node, k: int, rudder_rad: float = 0.2, source: str = 'pd') -> None:
    from kcs_interfaces.msg import RudderCommand
    node._on_command(RudderCommand(source=source, rudder_angle_rad=rudder_rad, step=k))


def _sim_restart(node) -> None:
    from kcs_interfaces.srv import Reset
    node._on_reset(Reset.Request(x_north_m=0.0, y_east_m=0.0, heading_rad=0.0, surge_mps=0.0),
                   Reset.Response())


def _sim_miss(node) -> None:
    """One lockstep tick after the controller has been silent for 5 s."""
    node._wait_start = time.monotonic() - 5.0
    node._lockstep_tick()


def _sim_surge_after_reset(node) -> float:
    from kcs_sim import constants as c
    from kcs_sim.model import U
    _sim_restart(node)
    return float(node.core.state_nd[U] * c.U_DES_MPS)


def _sim_misses_after_5s(node) -> int:
    _sim_restart(node)
    _sim_answer(node, 0)
    before = node.core.command_timeouts
    _sim_miss(node)
    return node.core.command_timeouts - before


def _sim_rudder_after_misses(misses: int) -> Callable:
    def probe(node) -> float:
        _sim_restart(node)
        _sim_answer(node, 0, 0.2)
        for _ in range(misses):
            _sim_miss(node)
        return round(node.core.last_applied.rudder_command_rad, 12)
    return probe


def _sim_obeys_ddpg(node) -> bool:
    k = node.core.step_index
    _sim_answer(node, k, 0.1, 'ddpg')
    return node.core.step_index > k


def _sim_wind_published(node) -> float:
    from kcs_interfaces.msg import Wind
    node._on_wind(Wind(speed_mps=15.0, from_direction_rad=1.0))
    sent = []
    node.pub_state.publish = sent.append
    node._publish()
    return sent[-1].wind_speed_mps


def _sim_may_start(node) -> bool:
    _sim_restart(node)
    return node._may_start()


def _sim_halts_at_path_end(node) -> bool:
    from kcs_interfaces.msg import GuidanceStatus
    from kcs_common import messages as m
    _sim_restart(node)
    node._on_status(GuidanceStatus(finished=True, step=0), m.TOPIC_GUIDANCE)
    return node._halted


def _sim_steps_of_five_answers(node) -> int:
    _sim_restart(node)
    for k in range(5):
        _sim_answer(node, k)
    return node.core.step_index


def _sim_reports_start_wait_after_2s(node) -> bool:
    """Whether a lockstep tick 2 s into an unanswered step 0 logs 'still at step 0'."""
    _sim_restart(node)
    said = []
    logger = node.get_logger()
    logger.warning = lambda text, *args, **kwargs: said.append(text)
    try:
        node._step0_since = time.monotonic() - 2.0
        node._lockstep_tick()
    finally:
        del logger.warning                   # the class's method again
    return any(text.startswith('still at step 0') for text in said)


def _ilos_run(node) -> tuple:
    """Three states off a quadrant_1 path, each with a 0.5 rad rudder: (psi_d, y_int)."""
    from kcs_guidance.paths import load_scenario
    from kcs_common import messages as m
    from kcs_sim.model import initial_state

    out = []
    node.pub.publish = out.append
    sc = load_scenario('quadrant_1')
    node._on_path(m.waypoint_path_msg(sc.name, (sc.start_x_L, sc.start_y_L), sc.waypoints_L))
    state = initial_state(u_nd=1.0, x_L=sc.start_x_L + 0.3, y_L=sc.start_y_L - 0.4)
    for k in range(3):
        node._on_state(m.ship_state_msg(state, step=k, time_s=5.6 * k, rudder_command_rad=0.5,
                                        controller='pd'))
    return (round(out[-1].desired_heading_rad, 12), round(out[-1].ilos_integral_m, 9))


def _pd_command(node) -> float:
    from kcs_interfaces.msg import GuidanceStatus, ShipState
    out = []
    node.pub.publish = out.append
    node._on_state(ShipState(step=0, heading_rad=0.0, yaw_rate_radps=0.002))
    node._on_guidance(GuidanceStatus(step=0, desired_heading_rad=0.2))
    return out[-1].rudder_angle_rad


def _pd_expected(node, got: float) -> bool:
    from kcs_guidance.pd import PDHeadingController
    from kcs_sim import constants as c
    p = node._p
    ref = PDHeadingController(p['kp'], p['kd'], math.radians(p['rudder_limit_deg']))
    return got == pytest.approx(ref.command(0.2, 0.0, 0.002 * c.TIME_SCALE_S), abs=1e-12)


def _sea_published(node) -> dict:
    """The sea state the disturbance node publishes (what the simulator applies), as a dict."""
    from kcs_common import messages as m
    from kcs_sim import sea_messages
    from kcs_sim.sea import to_dict
    sent = []
    node.pub_sea.publish = sent.append
    node._publish_sea()
    return to_dict(sea_messages.sea_state_from_msg(sent[-1]))


def _wind_sample(node) -> tuple:
    sent = []
    node.pub.publish = sent.append
    node._publish()
    return (round(sent[-1].speed_mps, 12), round(sent[-1].from_direction_rad, 12))


def _wind_model(attr: str) -> Callable:
    return lambda node: getattr(node.model, attr)


def _replay_message_spacing_s(node) -> float:
    """Wall seconds between two messages 1 s of bag time apart, by the replay's schedule."""
    if not node.clock.started:
        node.clock.start(time.monotonic(), 0)
    return node.clock.due_wall_s(2_000_000_000) - node.clock.due_wall_s(1_000_000_000)


def _fox_lookahead_drawn(node) -> float:
    """The lookahead distance the bridge draws the next state's scene with [L]."""
    from kcs_interfaces.msg import ShipState
    from kcs_foxglove import foxglove_bridge as fb
    drawn = []
    fake = SimpleNamespace(log=lambda *a, **k: None)
    node.channels[''] = SimpleNamespace(pose=fake, tf=fake, scene=fake, series=fake)
    real = fb.fc.scene_update
    fb.fc.scene_update = lambda view, lookahead_L: drawn.append(lookahead_L)
    try:
        node._probe_step = getattr(node, '_probe_step', -1) + 1
        node._on_state('', ShipState(step=node._probe_step, x_north_m=1.0))
    finally:
        fb.fc.scene_update = real
    return drawn[-1]


@dataclass
class Case:
    """One changeable parameter: a valid and an invalid value (and what the refusal must say),
    ``probe(node)`` the behaviour it governs, ``expect(node, after)`` (default: the probe
    changed), ``params`` the start-up overrides the check needs."""

    valid: Any
    invalid: Any
    says: str
    probe: Callable[[Any], Any]
    expect: Optional[Callable[[Any, Any], bool]] = None
    params: dict = field(default_factory=dict)


def _eq(value) -> Callable:
    return lambda node, after: after == pytest.approx(value)


def _sea(path: str, value) -> Callable:
    def check(node, after) -> bool:
        got = after
        for key in path.split('.'):
            got = got[key]
        return got == pytest.approx(value) if isinstance(value, float) else got == value
    return check


GM = {'gust_model': 'gauss_markov', 'gust_std_mps': 1.0}
CASES = {
    ('simulator', 'initial_surge_mps'): Case(6.0, 100.0, 'initial_surge_mps',
                                             _sim_surge_after_reset, _eq(6.0)),
    ('simulator', 'speed_up'): Case(
        4.0, 0.0, 'speed_up', lambda n: n._timer.timer_period_ns,
        lambda n, after: after == int(n._p['step_period_s'] / 4.0 * 1e9),
        {'mode': 'realtime'}),
    ('simulator', 'controller'): Case('ddpg', ' ', 'must not be empty', _sim_obeys_ddpg,
                                      _eq(True)),
    ('simulator', 'command_timeout_s'): Case(10.0, -1.0, 'command_timeout_s',
                                             _sim_misses_after_5s, _eq(0)),
    ('simulator', 'on_timeout'): Case('amidships', 'sideways', 'one of',
                                      _sim_rudder_after_misses(1), _eq(0.0)),
    ('simulator', 'hold_limit_steps'): Case(1, -1, 'hold_limit_steps',
                                            _sim_rudder_after_misses(2), _eq(0.0)),
    ('simulator', 'wind_enabled'): Case(False, 'yes', 'type', _sim_wind_published, _eq(0.0)),
    ('simulator', 'require_wind'): Case(True, 'yes', 'type', _sim_may_start, _eq(False)),
    ('simulator', 'require_sea_state'): Case(True, 'yes', 'type', _sim_may_start, _eq(False)),
    ('simulator', 'wait_for_subscribers'): Case(3, -1, 'wait_for_subscribers', _sim_may_start,
                                                _eq(False)),
    ('simulator', 'at_path_end'): Case('continue', 'explode', 'one of', _sim_halts_at_path_end,
                                       _eq(False)),
    ('simulator', 'max_steps'): Case(2, -1, 'max_steps', _sim_steps_of_five_answers, _eq(2)),
    ('simulator', 'publish_odom'): Case(False, 'no', 'type', lambda n: n.pub_odom is None,
                                        _eq(True)),
    ('simulator', 'start_wait_report_s'): Case(1.0, 0.0, 'start_wait_report_s',
                                               _sim_reports_start_wait_after_2s, _eq(True)),
    ('wind', 'speed_mps'): Case(12.0, -1.0, 'speed_mps', _wind_sample,
                                lambda n, a: a[0] == pytest.approx(12.0)),
    ('wind', 'from_direction_deg'): Case(90.0, 400.0, 'from_direction_deg', _wind_sample,
                                         lambda n, a: a[1] == pytest.approx(math.pi / 2)),
    ('wind', 'gust_model'): Case('gauss_markov', 'storm', 'one of', _wind_model('gust_model'),
                                 _eq('gauss_markov'), {'gust_std_mps': 2.0}),
    ('wind', 'gust_std_mps'): Case(3.0, -1.0, 'gust_std_mps', _wind_model('gust_std_mps'),
                                   _eq(3.0), GM),
    ('wind', 'gust_time_constant_s'): Case(30.0, 0.0, 'gust_time_constant_s',
                                           _wind_model('gust_time_constant_s'), _eq(30.0), GM),
    ('wind', 'direction_std_deg'): Case(5.0, -1.0, 'direction_std_deg',
                                        _wind_model('direction_std_rad'),
                                        _eq(math.radians(5.0)), GM),
    ('wind', 'seed'): Case(7, -1, 'seed', _wind_model('seed'), _eq(7), GM),
    ('disturbance', 'sea_state'): Case('bft4', 'no_such_sea', 'no_such_sea', _sea_published,
                                       _sea('name', 'bft4')),
    ('disturbance', 'wind_model'): Case('blendermann', 'x', 'one of', _sea_published,
                                        _sea('wind.model', 'blendermann')),
    ('disturbance', 'speed_mps'): Case(12.0, -1.0, 'speed_mps', _sea_published,
                                       _sea('wind.speed_mps', 12.0)),
    ('disturbance', 'from_direction_deg'): Case(90.0, math.nan, 'finite', _sea_published,
                                                _sea('wind.from_deg', 90.0)),
    ('disturbance', 'gust_model'): Case('gauss_markov', 'storm', 'one of', _sea_published,
                                        _sea('wind.gust.model', 'gauss_markov'),
                                        {'gust_std_mps': 1.0}),
    ('disturbance', 'gust_std_mps'): Case(2.0, math.nan, 'finite', _sea_published,
                                          _sea('wind.gust.std_mps', 2.0), GM),
    ('disturbance', 'gust_time_constant_s'): Case(30.0, -5.0, 'time_constant_s', _sea_published,
                                                  _sea('wind.gust.time_constant_s', 30.0), GM),
    ('disturbance', 'direction_std_deg'): Case(5.0, -1.0, 'direction_std_deg', _sea_published,
                                               _sea('wind.gust.direction_std_deg', 5.0), GM),
    ('disturbance', 'seed'): Case(7, -1, 'seed', _sea_published, _sea('wind.gust.seed', 7), GM),
    ('disturbance', 'current_speed_mps'): Case(0.5, -1.0, 'speed_mps', _sea_published,
                                               _sea('current.speed_mps', 0.5)),
    ('disturbance', 'current_to_deg'): Case(45.0, math.nan, 'finite', _sea_published,
                                            _sea('current.to_deg', 45.0)),
    ('disturbance', 'tidal_amplitude_mps'): Case(0.3, -1.0, 'tidal_amplitude_mps',
                                                 _sea_published,
                                                 _sea('current.tidal_amplitude_mps', 0.3),
                                                 {'tidal_period_s': 3600.0}),
    ('disturbance', 'tidal_period_s'): Case(3600.0, -1.0, 'tidal_period_s', _sea_published,
                                            _sea('current.tidal_period_s', 3600.0)),
    ('disturbance', 'tidal_phase_deg'): Case(30.0, math.nan, 'finite', _sea_published,
                                             _sea('current.tidal_phase_deg', 30.0)),
    ('disturbance', 'propeller_rps'): Case(1.5, -1.0, 'propeller_rps', _sea_published,
                                           _sea('propeller_rps', 1.5)),
    ('ilos', 'lookahead_L'): Case(5.0, 0.0, 'lookahead_L', _ilos_run),
    ('ilos', 'integral_gain'): Case(1.0, -1.0, 'integral_gain', _ilos_run),
    ('ilos', 'control_period_s'): Case(20.0, 0.0, 'control_period_s', _ilos_run),
    ('ilos', 'rudder_limit_deg'): Case(20.0, 0.5, 'rudder_limit_deg', _ilos_run),
    ('pd_controller', 'kp'): Case(1.0, -1.0, 'kp', _pd_command, _pd_expected),
    ('pd_controller', 'kd'): Case(0.0, math.nan, 'kd', _pd_command, _pd_expected),
    ('pd_controller', 'rudder_limit_deg'): Case(10.0, 0.5, 'rudder_limit_deg', _pd_command,
                                                _pd_expected),
    ('replay', 'rate'): Case(4.0, 0.0, 'rate', _replay_message_spacing_s, _eq(0.25)),
    ('replay', 'loop'): Case(True, 'yes', 'type', lambda n: n._another_pass(True), _eq(True)),
    ('foxglove_bridge', 'lookahead_L'): Case(5.0, 0.0, 'lookahead_L', _fox_lookahead_drawn,
                                             _eq(5.0)),
}


# --- the inventory ------------------------------------------------------------------------------
def test_every_node_module_with_parameters_is_listed():
    declaring = set()
    for py in SRC.glob('*/*/*.py'):
        if re.search(r'= declare_parameters\(self\b', py.read_text()):
            declaring.add(f'{py.parent.name}.{py.stem}')
    assert declaring == {mod for mod, *_ in NODES.values()}


def test_every_changeable_parameter_has_a_behaviour_check():
    changeable = {(node, s.name) for node in NODES for s in specs_of(node) if not s.read_only}
    assert changeable - set(CASES) == set(), 'changeable parameters without a behaviour check'
    assert set(CASES) - changeable == set(), 'checks of parameters that are not changeable'


def test_each_description_says_whether_param_set_applies():
    from kcs_common.node_utils import description_of
    for node in NODES:
        for spec in specs_of(node):
            text = description_of(spec)
            assert ('read-only' in text) == spec.read_only, (node, spec.name, text)


# --- in process: the behaviour ---------------------------------------------------------------
@pytest.fixture
def make_node(tmp_path):
    """Factory: a node of NODES in rclpy's default context, with start-up overrides."""
    import rclpy
    made = []

    def make(name: str, params: dict):
        overrides = {**base_params(name, tmp_path), **params}
        args = ['--ros-args'] + [a for k, v in overrides.items() for a in ('-p', f'{k}:={v}')]
        rclpy.init(args=args)
        module, cls, *_ = NODES[name]
        node = getattr(importlib.import_module(module), cls)()
        made.append(node)
        return node

    yield make
    for node in made:
        closer = getattr(node, 'close', None)
        if callable(closer):
            closer()
        node.destroy_node()
    rclpy.try_shutdown()


def _set(node, name, value):
    from rclpy.parameter import Parameter
    return node.set_parameters([Parameter(name, value=value)])[0]


@pytest.mark.parametrize('key', sorted(CASES), ids=lambda k: f'{k[0]}-{k[1]}')
def test_param_set_changes_behaviour_and_an_invalid_value_changes_nothing(make_node, key):
    name, param = key
    case = CASES[key]
    node = make_node(name, case.params)
    old = node.get_parameter(param).value
    before = case.probe(node)
    refused = _set(node, param, case.invalid)
    assert not refused.successful, f'{param} = {case.invalid!r} accepted'
    assert case.says in refused.reason, refused.reason
    assert node.get_parameter(param).value == old or (
        isinstance(old, float) and math.isnan(old))
    assert case.probe(node) == before, 'an invalid value changed the behaviour'
    accepted = _set(node, param, case.valid)
    assert accepted.successful, accepted.reason
    assert node.get_parameter(param).value == case.valid
    after = case.probe(node)
    assert after != before, f'{param} = {case.valid!r} changed nothing'
    if case.expect is not None:
        assert case.expect(node, after), (param, before, after)


@pytest.mark.parametrize('name', sorted(NODES))
def test_read_only_parameters_refuse_a_set_and_keep_their_value(make_node, name):
    node = make_node(name, {})
    for spec in specs_of(name):
        if not spec.read_only:
            continue
        old = node.get_parameter(spec.name).value
        refused = _set(node, spec.name, old)
        assert not refused.successful and 'read-only' in refused.reason, (spec.name,
                                                                          refused.reason)
        assert node.get_parameter(spec.name).value == old


def test_disturbance_refuses_a_change_a_named_sea_state_would_ignore(make_node):
    node = make_node('disturbance', {'sea_state': 'bft4'})
    before = _sea_published(node)
    refused = _set(node, 'speed_mps', 3.0)
    assert not refused.successful and 'sea_state' in refused.reason, refused.reason
    assert _sea_published(node) == before
    from rclpy.parameter import Parameter
    both = node.set_parameters_atomically([Parameter('sea_state', value=''),
                                           Parameter('speed_mps', value=3.0)])
    assert both.successful, both.reason
    assert _sea_published(node)['wind']['speed_mps'] == 3.0


# --- as processes: the parameter services ------------------------------------------------------
def _call(ros_node, client, request, timeout_s: float = 60.0):
    future = client.call_async(request)
    assert roskit.wait_until(future.done, timeout_s, executor=ros_node.executor_), \
        f'no answer from {client.srv_name} within {timeout_s} s'
    return future.result()


def _value_of(ros_node, get_client, name: str):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    res = _call(ros_node, get_client, GetParameters.Request(names=[name]))
    return parameter_value_to_python(res.values[0])


def _service_set(ros_node, set_client, name: str, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return _call(ros_node, set_client, req).results[0]


@pytest.mark.parametrize('name', sorted(NODES))
def test_param_services_of_a_running_node(node_process, ros_node, tmp_path, name):
    """`ros2 param set` as the CLI does it: read-only refused, invalid refused and unchanged,
    valid accepted and read back (the valid values that need a prepared node are left out)."""
    from rcl_interfaces.srv import GetParameters, SetParameters

    _, _, package, executable = NODES[name]
    proc = node_process(package, executable, params=base_params(name, tmp_path))
    set_client = ros_node.create_client(SetParameters, f'/{name}/set_parameters')
    get_client = ros_node.create_client(GetParameters, f'/{name}/get_parameters')
    assert roskit.wait_until(lambda: set_client.service_is_ready()
                             and get_client.service_is_ready(), 120.0,
                             executor=ros_node.executor_), proc.output()[-2000:]
    for spec in specs_of(name):
        old = _value_of(ros_node, get_client, spec.name)
        case = CASES.get((name, spec.name))
        if case is None:
            res = _service_set(ros_node, set_client, spec.name, old)
            assert not res.successful and 'read-only' in res.reason, (spec.name, res.reason)
            continue
        res = _service_set(ros_node, set_client, spec.name, case.invalid)
        assert not res.successful and case.says in res.reason, (spec.name, res.reason)
        assert _value_of(ros_node, get_client, spec.name) == old
        if case.params or (name, spec.name) == ('simulator', 'controller'):
            continue   # needs a prepared node: checked in process above
        res = _service_set(ros_node, set_client, spec.name, case.valid)
        assert res.successful, (spec.name, res.reason)
        assert _value_of(ros_node, get_client, spec.name) == case.valid
        res = _service_set(ros_node, set_client, spec.name, old)   # the next one from the start
        assert res.successful, (spec.name, res.reason)
    assert proc.alive(), proc.output()[-2000:]


def test_a_rate_change_while_playing_neither_jumps_nor_stalls():
    """kcs_recording.playback: before the change the old rate, after it the new one, and the
    bag time reached at the change is where the new schedule starts."""
    from kcs_recording.playback import PlaybackClock
    clock = PlaybackClock(1.0)
    clock.start(100.0, 5_000_000_000)                       # bag 5 s due at wall 100 s
    assert clock.due_wall_s(7_000_000_000) == pytest.approx(102.0)
    clock.set_rate(4.0, 101.0)                              # at wall 101 s: bag 6 s reached
    assert clock.bag_ns_at(101.0) == pytest.approx(6e9)
    assert clock.due_wall_s(6_000_000_000) == pytest.approx(101.0)
    assert clock.due_wall_s(10_000_000_000) == pytest.approx(102.0)   # 4 bag s in 1 wall s
    with pytest.raises(ValueError, match='rate'):
        clock.set_rate(0.0, 102.0)
