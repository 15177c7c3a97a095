"""`ros2 run kcs_experiments run_scenario`: one scenario, one controller, through the ROS graph.

Starts the graph as processes through `ros2 run` (simulator, wind when the scenario has wind,
path, ILOS + PD or the DDPG agent, recorder), waits until the controller reports the path
finished or a time limit (simulated seconds) passes, and stops everything cleanly (the
simulator first, the recorder last, so that the recording holds every published state). It
writes `run.yaml` beside the bag with what the comparison needs (path, wind, controller,
completed, simulated and wall time, real-time factor, any controller swap).

The same commands work on a full ROS 2 install (the real `ros2 run`) and with the wheels
(the ros2_standin package). Example:

    ros2 run kcs_experiments run_scenario --scenario ellipse_calm --controller pd \\
        --out runs/ellipse_calm_pd

`--namespace /ship1` runs the whole graph in that namespace (every node started with
`-r __ns:=/ship1`, and `-r /clock:=/ship1/clock` so that each ship keeps its own simulation
clock); the runner's own monitor, services and topics are the namespace's. Several runs with
different namespaces (and one in the root) can share a domain at the same time; each bag
holds its ship's topics under their root names, so that `compare` and `replay` read it like
any other (docs/architecture.md, "Several ships"). Without it, the root namespace, as before.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import yaml

from kcs_guidance.paths import ScenarioError, check_acceptance, load_scenario
from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_common.config_io import quote
from kcs_sim.simulator_node import STEP_PERIOD_S, STEPS_LINE
from kcs_common.messages import STATUS_TOPIC_OF as STATUS_TOPICS
from kcs_sim.sea import parameters_of
from kcs_sim.simulator_core import Steering
from kcs_experiments.processes import NodeProcess, dds_environment

CONTROLLERS = ('pd', 'ddpg', 'nmpc')
#: (package, executable) of each controller's nodes besides the simulator
CONTROLLER_NODES = {'pd': [('kcs_guidance', 'ilos'), ('kcs_guidance', 'pd_controller')],
                    'ddpg': [('kcs_drl_agent', 'agent')], 'nmpc': [('kcs_nmpc', 'nmpc')]}
#: the executables that listen to the ship state: the simulator waits for each to subscribe
STATE_LISTENERS = {'recorder'} | {exe for nodes in CONTROLLER_NODES.values() for _, exe in nodes}


def scenario_labels(scenario) -> Dict[str, str]:
    """The comparison's labels: path ('ellipse', 'eight', 'quadrant_1', ...) and wind."""
    name = scenario.name
    for suffix in ('_calm', '_wind'):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    return {'path': name, 'wind': 'calm' if scenario.is_calm else 'wind'}


def namespace_of(text: Optional[str]) -> str:
    """The namespace of ``--namespace`` ('/ship1'; '' for the root, from '', '/' or None);
    ValueError naming the problem for an invalid one."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    ns = (text or '').strip()
    if ns in ('', '/'):
        return ''
    ns = '/' + ns.strip('/') if not ns.startswith('/') else ns.rstrip('/')
    try:
        validate_namespace(ns)
    except InvalidNamespaceException as exc:
        raise ValueError(f'--namespace {quote(text, 80)} is not a ROS namespace: '
                         f"{str(exc).splitlines()[0].rstrip(':')}") from None
    return ns


def namespace_ros_args(namespace: str) -> List[str]:
    """`--ros-args` of a node of a run in ``namespace`` (none in the root): the namespace, and
    the ship's own clock (/clock remapped into it, for the simulator and every sim-time node)."""
    if not namespace:
        return []
    return ['-r', f'__ns:={namespace}', '-r', f'{m.TOPIC_CLOCK}:={namespace}{m.TOPIC_CLOCK}']


def graph_nodes(scenario, controller: str, out: Path, *, mode: str = 'lockstep',
                speed_up: float = 1.0, swap: Optional[Tuple[str, int]] = None,
                agent_model: Optional[str] = None, namespace: str = '',
                max_steps: int = 0) -> List[tuple]:
    """(package, executable, params) of every node of one run (in ``namespace``: the
    simulator's finished topic is the namespace's; ``max_steps``: the simulator halts at that
    step, 0 = never; ``swap`` (controller, step): every controller runs, and the simulator
    obeys that one from that step on)."""
    sim = {
        'initial_x_north_m': scenario.start_x_L * c.L_M,
        'initial_y_east_m': scenario.start_y_L * c.L_M,
        'initial_heading_rad': scenario.start_psi_rad,
        'initial_surge_mps': scenario.start_u_nd * c.U_DES_MPS,
        'mode': mode, 'speed_up': float(speed_up), 'controller': controller,
        'require_wind': not scenario.is_calm,
    }
    if max_steps:
        sim['max_steps'] = int(max_steps)
    nodes = [('kcs_recording', 'recorder', {'output': str(out)}),
             # The start is the simulator's parameters above: the path node leaves it alone.
             ('kcs_guidance', 'path', {'scenario': scenario.source
                                       if os.path.isfile(scenario.source) else scenario.name,
                                       'set_start': False})]
    if scenario.sea is not None:   # wind model, gusts, current, revolutions: the sea node
        nodes.append(('kcs_sim', 'disturbance', parameters_of(scenario.sea)))
        sim.update(require_wind=False, require_sea_state=True, initial_surge_mps=(
            scenario.sea.start_u_nd(scenario.start_u_nd) * c.U_DES_MPS))
    elif not scenario.is_calm:
        nodes.append(('kcs_sim', 'wind', {'speed_mps': float(scenario.wind_speed_mps),
                                          'from_direction_deg': float(scenario.wind_from_deg)}))
    involved = [controller] + ([swap[0]] if swap and swap[0] != controller else [])
    for name in CONTROLLERS:
        if name in involved:
            nodes += [(pkg, exe, {'model': agent_model} if exe == 'agent' and agent_model
                       else {}) for pkg, exe in CONTROLLER_NODES[name]]
    # Nobody may miss the start: the simulator holds step 0 until every node that listens to the
    # ship state (the recorder, the controllers) is matched.
    if not swap:
        sim['finished_topic'] = namespace + STATUS_TOPICS[controller]
    else:
        # No finished_topic: the simulator holds at the path end that the controller steering
        # the step says, as the monitor does (before, a swap run sailed on until the runner
        # halted it). Both controllers follow the run from state 0 (an agent that got its path
        # late would start from a later state, and a swap to it could be refused).
        sim['wait_for_sources'] = ','.join(involved)   # their command sources
        # The simulator swaps itself at the step: exact in lockstep and in real time.
        sim['swap_to'], sim['swap_at_step'] = swap[0], int(swap[1])
    sim['wait_for_subscribers'] = sum(1 for _, exe, _ in nodes if exe in STATE_LISTENERS)
    nodes.append(('kcs_sim', 'simulator', sim))
    for _, _, params in nodes:
        params.setdefault('use_sim_time', True)
    # The simulator owns the clock: it must not wait for one.
    nodes[-1][2]['use_sim_time'] = False
    return nodes


class Monitor:
    """Watches the controllers' status topics (an rclpy node of its own context).

    Only the low-rate status streams are taken (one message per step and controller): a
    Python subscriber to every topic would fall behind a lockstep run at hundreds of steps per
    second and stop it late.
    """

    def __init__(self, controller: str, namespace: str = '',
                 swap: Optional[Tuple[str, int]] = None):
        import rclpy
        from kcs_interfaces.msg import GuidanceStatus
        from kcs_common.node_utils import QOS_HISTORY

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.namespace = namespace   # '' (root) or '/ship1': the graph's names are under it
        self.node = rclpy.create_node('scenario_monitor', context=self.context,
                                      **({'namespace': namespace} if namespace else {}))
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.controller = controller
        # The controller of each step: a swap (controller, step) is obeyed from that step on.
        self.steering = Steering(controller)
        if swap is not None:
            self.steering.set(swap[1], swap[0])
        self.last_status = None
        self.count = 0
        self.finished = False
        for name, topic in STATUS_TOPICS.items():
            self.node.create_subscription(
                GuidanceStatus, namespace + topic, lambda msg, n=name: self._on_status(n, msg),
                QOS_HISTORY)

    def missing_nodes(self, names) -> list:
        """Those of the node ``names`` (the graph's, under the monitor's namespace) that
        the monitor does not see yet."""
        seen = {f"{ns.rstrip('/')}/{n}" for n, ns in self.node.get_node_names_and_namespaces()}
        return [n for n in names if f'{self.namespace}/{n}' not in seen]

    def steering_at(self, step: int) -> str:
        """The controller whose commands the simulator applies at ``step``."""
        return self.steering.at(step)

    def _on_status(self, name: str, msg) -> None:
        if name != self.steering_at(msg.step):
            return
        self.last_status = msg
        self.count += 1
        if msg.finished:
            self.finished = True

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def sim_time_s(self) -> float:
        """Simulation time of the last status of the active controller [s]."""
        s = self.last_status
        return 0.0 if s is None else m.stamp_to_seconds(s.header.stamp)

    def wait_status(self, node: str, predicate, timeout_s: float = 10.0) -> Optional[dict]:
        """Ask the graph's ``node`` for its ``~/status`` (std_srvs/Trigger, JSON) until
        ``predicate(answer)`` holds; that answer, or None after ``timeout_s`` [s]."""
        import json

        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, f'{self.namespace}/{node}/status')
        end = time.monotonic() + timeout_s
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                return None
            while time.monotonic() < end:
                future = client.call_async(Trigger.Request())
                while not future.done() and time.monotonic() < end:
                    self.executor.spin_once(timeout_sec=0.02)
                if future.done() and future.result() is not None:
                    answer = json.loads(future.result().message)
                    if predicate(answer):
                        return answer
                self.spin_for(0.05)
            return None
        finally:
            self.node.destroy_client(client)

    def recorder_has(self, topic: str, stamp_ns: int, timeout_s: float = 10.0) -> bool:
        """Wait until the recorder wrote ``topic`` up to ``stamp_ns`` (its ~/status service)."""
        def has(answer: dict) -> bool:
            last = answer.get('topics', {}).get(topic, {}).get('last_stamp_ns')
            return last is not None and last >= stamp_ns

        return self.wait_status('recorder', has, timeout_s) is not None

    def close(self) -> None:
        import rclpy

        self.executor.remove_node(self.node)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def run_scenario(scenario_name: str, controller: str, out: Path, *, attempts: int = 3,
                 log=print, **kwargs) -> dict:
    """Run one scenario through the graph, record it to ``out``; return the run summary.

    A graph whose processes did not find each other (nothing moved past step 0 before the
    stall timeout, and no node said why) is stopped and started again, up to ``attempts``
    times in all; the summary says how many. A node that did say why (an error or a refused
    path in its log) ends the run with that reason (RuntimeError), never a retry.
    Keyword arguments: see :func:`run_once`.
    """
    out = Path(out)
    for attempt in range(1, attempts + 1):
        summary = run_once(scenario_name, controller, out, log=log, **kwargs)
        stuck = summary['end_reason'] == 'stalled' and summary['steps'] == 0
        if stuck and summary.get('node_problems'):
            raise RuntimeError(f"{out.name}: the graph did not start; the nodes said:\n  "
                               + '\n  '.join(summary['node_problems']))
        if not stuck or attempt == attempts:
            summary['attempts'] = attempt
            if 'swap' in summary:
                _settle_swap(summary, out, log)
            if stuck:
                log(f'  {out.name}: the graph never started in {attempts} attempts')
            with open(out / 'run.yaml', 'w') as f:
                yaml.safe_dump(summary, f, sort_keys=False)
            return summary
        log(f'  {out.name}: the graph did not start (no node reported a problem; DDS '
            'discovery?); trying again')
        shutil.rmtree(out)
    raise AssertionError('not reached')


def check_scenario_for(scenario, controllers, agent_model: Optional[str] = None) -> None:
    """Refuse (ScenarioError) a scenario that one of ``controllers`` would refuse, with its
    reason: each node's circles of acceptance (the ILOS node's defaults, the policy's)."""
    from kcs_guidance.controllers import PDILOSConfig

    for name in controllers:
        if name == 'pd':
            cfg = PDILOSConfig()
            check_acceptance(scenario, cfg.switch_radius_L, cfg.final_radius_L, 'the ILOS node')
        elif name == 'ddpg':
            from kcs_drl_agent.controller import DDPGController, resolve_policy
            from kcs_drl_agent.policy import PolicyLoadError

            try:   # a shipped name or a file, as the agent node's 'model' takes it
                agent = DDPGController.from_file(resolve_policy(agent_model or ''))
            except (PolicyLoadError, OSError, ValueError) as exc:
                raise ValueError(f'cannot load the agent policy: {exc}') from None
            check_acceptance(scenario, agent.switch_radius_L, agent.final_radius_L,
                             'the DDPG agent')
        elif name == 'nmpc':
            from kcs_nmpc.nmpc import NMPCConfig

            cfg = NMPCConfig()
            check_acceptance(scenario, cfg.switch_radius_L, cfg.final_radius_L, 'the NMPC node')


def node_problems(procs: Dict[str, NodeProcess], limit: int = 5) -> List[str]:
    """'node: line' for the errors and refusals in the nodes' logs (at most ``limit``)."""
    found = []
    for name, proc in procs.items():
        for line in proc.output().splitlines():
            if '[ERROR]' in line or 'refused' in line or 'Traceback' in line:
                found.append(f'{name}: {quote(line.strip(), 300)[1:-1]}')
    return found[:limit]


def simulator_steps(proc: Optional[NodeProcess]) -> Optional[int]:
    """The simulator's own step count from its last log line (None if it did not write it)."""
    if proc is None:
        return None
    hits = re.findall(re.escape(STEPS_LINE) + r' (\d+)', proc.output())
    return int(hits[-1]) if hits else None


def recorded_swap(bag: Path, requested: dict, log=print) -> Optional[dict]:
    """The swap as the recording shows it: the step where the new controller's first command
    applied (`compare.controller_swaps`), so that run.yaml, the demo and the report agree;
    None if it shows none, ``requested`` if it cannot be read."""
    from kcs_experiments.comparison.loading import controller_swaps
    from kcs_recording import bag_io

    try:
        state = bag_io.read_run(bag).state
    except (bag_io.BagError, ValueError) as exc:
        log(f'  {bag.name}: swap not read from the recording ({exc}); the request time kept')
        return requested
    swaps = controller_swaps(state.time_s, state.controller, state.step)
    if not swaps:
        return None
    first = swaps[0]
    return {'at_time_s': first['at_time_s'], 'at_step': first['at_step'],
            'from': first['from'], 'to': first['to'],
            'requested_at_time_s': requested.get('requested_at_time_s')}


def run_once(scenario_name: str, controller: str, out: Path, *, mode: str = 'lockstep',
             speed_up: float = 1.0, time_limit_s: Optional[float] = None,
             swap_at_s: Optional[float] = None, swap_to: Optional[str] = None,
             agent_model: Optional[str] = None, log=print,
             stall_timeout_s: float = 15.0, namespace: str = '') -> dict:
    """One attempt of :func:`run_scenario` (no retry); the caller writes ``run.yaml``.

    Steps: check the scenario against the controllers, start the graph, watch it until the
    path is finished, the time limit, or a stall, have the recording confirmed up to its
    last state (:func:`_end_run`), stop the nodes
    (the simulator first, the recorder last), and summarise (``steps``: the simulator's).
    ``namespace`` ('/ship1', '' for the root): the graph's, see :func:`namespace_of`.
    """
    namespace = namespace_of(namespace)
    scenario = load_scenario(scenario_name)
    if controller not in CONTROLLERS:
        raise ValueError(f'controller must be one of {CONTROLLERS}, got {controller!r}')
    swap = swap_to is not None and swap_at_s is not None
    check_scenario_for(scenario, {controller, swap_to} - {None} if swap else {controller},
                       agent_model)
    if time_limit_s is None:
        # Generous: the path length at design speed, three times over, plus 10 minutes.
        time_limit_s = 3.0 * scenario.length_L * c.TIME_SCALE_S + 600.0
    limit_steps = first_step_at(time_limit_s)
    # The simulator swaps itself at the swap's step (swap_to, swap_at_step): exact in both
    # modes, as in-process (a swap made when the runner saw the time came late, in lockstep by
    # tens of steps, since the ship runs ahead of the runner).
    swap_plan = (swap_to, first_step_at(swap_at_s, 'swap time')) if swap else None
    if swap_plan is not None:
        log(f'  swap {controller} -> {swap_to} at step {swap_plan[1]} (t = '
            f'{swap_plan[1] * STEP_PERIOD_S:.1f} s, the first step at or past {swap_at_s:.1f} s)')
    out = Path(out)
    if out.exists():
        raise FileExistsError(f'{out} exists: choose another --out or remove it')
    out.parent.mkdir(parents=True, exist_ok=True)
    nodes = graph_nodes(scenario, controller, out, mode=mode, speed_up=speed_up,
                        swap=swap_plan, agent_model=agent_model, namespace=namespace,
                        max_steps=limit_steps)
    log_dir = Path(os.environ.get('KCS_LOG_DIR', out.parent / 'logs')) / out.name
    monitor = Monitor(controller, namespace, swap=swap_plan)
    procs: Dict[str, NodeProcess] = {}
    wall0 = time.monotonic()
    try:
        for package, exe, params in nodes:
            procs[exe] = NodeProcess(package, exe, params=params, log_dir=log_dir,
                                     ros_args=namespace_ros_args(namespace))
        reason = _watch(monitor, procs, limit_steps, stall_timeout_s, log)
        wall = time.monotonic() - wall0
        _end_run(monitor, procs, reason, log)
    finally:
        _stop_graph(procs)
        monitor.close()
    summary = _summary(scenario, controller, mode, reason, monitor, procs, wall, log)
    if namespace:
        summary['namespace'] = namespace
    if swap_plan is not None:   # the plan; run_scenario settles it from the recording
        summary['swap'] = {'at_time_s': swap_plan[1] * STEP_PERIOD_S, 'at_step': swap_plan[1],
                           'from': controller, 'to': swap_to, 'requested_at_time_s': swap_at_s}
    return summary


def _settle_swap(summary: dict, bag: Path, log) -> None:
    """The planned swap (``summary['swap']``, from :func:`run_once`) as the recording shows it:
    ``swap`` (:func:`recorded_swap`) and the controller 'from->to'; or, where the recording
    shows none (the run ended at or before the swap's step, or the simulator did not make
    it), ``swap_not_done`` with the reason and a warning, so that the run is mistaken neither
    for a swap run nor for a plain one."""
    plan = summary.pop('swap')
    made = recorded_swap(bag, plan, log)
    if made is not None:
        summary['swap'], summary['controller'] = made, f"{made['from']}->{made['to']}"
        return
    why = (f"the run ended at step {summary['steps']}, before the swap's step "
           f"{plan['at_step']}" if summary['steps'] <= plan['at_step']
           else "the recording shows no swap (the simulator's log says why)")
    summary['swap_not_done'] = {k: plan[k] for k in ('requested_at_time_s', 'at_step', 'from',
                                                     'to')}
    summary['swap_not_done']['not_done'] = why
    log(f"  warning: the swap to {plan['to']!r} requested at t = "
        f"{plan['requested_at_time_s']:.1f} s was not made: {why}")


#: Wall seconds the graph's nodes may take to appear before the run counts as stalled. A node
#: still starting is not a stall: under load the agent's imports (torch) alone took 7 s and
#: the 15 s stall clock, counted from the first process start, ended a run in the soak.
START_TIMEOUT_S = 180.0


def first_step_at(time_s: float, what: str = 'time limit') -> int:
    """The first step whose time is at or past ``time_s`` [s] of simulated time (a time
    limit's, the simulator's ``max_steps``, or a swap's, its ``swap_at_step``; at least 1).
    ValueError naming ``what`` if it is not a positive number of seconds."""
    if not (time_s > 0.0 and math.isfinite(time_s)):
        raise ValueError(f'{what} must be a positive number of seconds, got {time_s!r}')
    # 1e-9: a time of exactly k steps (k * STEP_PERIOD_S) is step k, not k + 1.
    return max(1, min(10**9, math.ceil(time_s / STEP_PERIOD_S - 1e-9)))


def _watch(monitor: Monitor, procs: Dict[str, NodeProcess], limit_steps: int,
           stall_timeout_s: float, log) -> str:
    """Spin the monitor until finished / time limit / stall: the end reason.

    The time limit is the simulator's own (``max_steps`` = ``limit_steps``, set at its
    start): it halts there, exactly, and the run ends once the controller's status of that
    step arrives (a limit watched here on the clock was passed by hundreds of steps in
    lockstep before the runner saw it).

    The stall clock (``stall_timeout_s`` without a new state) runs once every node of the
    graph is visible to the monitor; until then only ``START_TIMEOUT_S`` applies.
    """
    last_count = 0
    t0 = last_change = time.monotonic()
    waiting_for, next_look = list(procs), 0.0
    while True:
        monitor.spin_for(0.05)
        now = time.monotonic()
        if waiting_for and now >= next_look:
            waiting_for, next_look = monitor.missing_nodes(waiting_for), now + 0.5
            last_change = now
            if waiting_for and now - t0 > START_TIMEOUT_S:
                log(f'  nodes not in the graph after {START_TIMEOUT_S:g} s: {waiting_for}')
                return 'stalled'
        for name, proc in procs.items():
            if not proc.alive():
                raise RuntimeError(f'node {name} exited with code {proc.proc.returncode}:\n'
                                   + proc.output()[-2000:])
        if monitor.finished:
            return 'finished'
        if monitor.last_status is not None and monitor.last_status.step >= limit_steps:
            return 'time_limit'
        if monitor.count != last_count:
            last_count, last_change = monitor.count, time.monotonic()
        elif time.monotonic() - last_change > stall_timeout_s:
            return 'stalled'


#: Wall seconds the simulator may take to halt after the finished status reached the runner.
HALT_TIMEOUT_S = 30.0


def _end_run(monitor: Monitor, procs: Dict[str, NodeProcess], reason: str, log) -> None:
    """Have the recording confirmed up to the run's last state, before anything stops.

    A finished run halts by itself (``at_path_end`` hold, at the path end that the controller
    steering the step says: in a swap run too), and so does one at its time limit
    (``max_steps``, :func:`graph_nodes`); the runner then waits for the simulator's last state
    in the bag. A stalled graph is not asked: its recording is confirmed up to the last status.
    """
    _confirm_recording(monitor, procs, log, halted=reason in ('finished', 'time_limit'))


def _confirm_recording(monitor: Monitor, procs: Dict[str, NodeProcess], log, *,
                       halted: bool) -> None:
    """Before anything stops: the recording must hold the run up to its last state.

    The last status is the controller's (finished, unless the run ended otherwise). With
    ``halted`` (the simulator stopped advancing, at the path end or at its time limit) the
    last state is the simulator's own (``~/status``): it may have taken more steps before it
    halted, and stopping it before that state reached the recorder lost it (CI: a bag one
    state short, three runs at once).
    """
    if monitor.last_status is None or 'recorder' not in procs:
        return
    status_ns = m.stamp_to_ns(monitor.last_status.header.stamp)
    state_ns = status_ns
    if halted and 'simulator' in procs:
        sim = monitor.wait_status('simulator', lambda a: a.get('halted'), HALT_TIMEOUT_S)
        if sim is None or sim.get('stamp_ns') is None:
            log(f'  warning: the simulator did not say it halted in {HALT_TIMEOUT_S:g} s; the '
                'recording is confirmed up to the last status only')
        else:
            state_ns = max(state_ns, int(sim['stamp_ns']))
    for topic, stamp_ns in ((m.TOPIC_STATE, state_ns),
                            (STATUS_TOPICS[monitor.steering_at(monitor.last_status.step)],
                             status_ns)):
        if not monitor.recorder_has(topic, stamp_ns):
            log(f'  warning: the recorder did not confirm {topic} up to the end')


def _stop_graph(procs: Dict[str, NodeProcess]) -> None:
    """Simulator first (no more states), then the controllers, the recorder last."""
    controllers = [exe for nodes in CONTROLLER_NODES.values() for _, exe in reversed(nodes)]
    for name in ['simulator', *controllers, 'wind', 'disturbance', 'path']:
        if name in procs:
            procs[name].stop()
    if 'recorder' in procs:
        procs['recorder'].stop()
    for name, proc in procs.items():   # any other node of the graph, last
        if name != 'recorder' and proc.alive():
            proc.stop()


def _summary(scenario, controller: str, mode: str, reason: str, monitor: Monitor,
             procs: Dict[str, NodeProcess], wall: float, log) -> dict:
    """The run summary; ``steps`` is the simulator's own step count (its last log line)."""
    steps = simulator_steps(procs.get('simulator'))
    if steps is None:
        steps = monitor.last_status.step if monitor.last_status is not None else 0
        log('  warning: the simulator did not report its step count; the last status step '
            'is used')
    sim_time = monitor.sim_time_s()
    labels = scenario_labels(scenario)
    summary = {
        'scenario': scenario.name, 'path': labels['path'], 'wind': labels['wind'],
        'controller': controller, 'mode': mode, 'completed': reason == 'finished',
        'end_reason': reason, 'steps': int(steps),
        'sim_time_s': sim_time, 'wall_time_s': wall,
        'real_time_factor': sim_time / wall if wall > 0 else None,
        'wind_speed_mps': float(scenario.wind_speed_mps),
        'wind_from_deg': float(scenario.wind_from_deg),
    }
    if reason == 'stalled' and steps == 0:
        summary['node_problems'] = node_problems(procs)
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', required=True, help='scenario name or YAML file')
    parser.add_argument('--controller', default='pd', choices=CONTROLLERS)
    parser.add_argument('--out', required=True, help='rosbag2 folder to create (runs/NAME)')
    parser.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'))
    parser.add_argument('--speed-up', type=float, default=20.0,
                        help='real-time mode: simulated seconds per wall second')
    parser.add_argument('--time-limit-s', type=float, default=None,
                        help='simulated seconds before giving up: the simulator halts at the '
                             'first step at or past it (default: from the path length)')
    parser.add_argument('--swap-at-s', type=float, default=None,
                        help='swap the controller at the first step at or past this simulated '
                             'time [s], exactly (the simulator swaps itself there)')
    parser.add_argument('--swap-to', choices=CONTROLLERS, default=None)
    parser.add_argument('--agent-model', default=None,
                        help="the DDPG agent's policy: a shipped name (ddpg_paper, sac_paper, "
                             "preview, groups/<name>_s<k>) or a file (default ddpg_paper)")
    parser.add_argument('--namespace', default='',
                        help='run the whole graph in this ROS namespace (e.g. /ship1; default: '
                             'the root), beside other runs in the same domain')
    parser.add_argument('--attempts', type=int, default=3,
                        help='start a graph that never started again, up to this many times '
                             'in all (1: no retry)')
    args = parser.parse_args(argv)
    os.environ.update(dds_environment())   # before the monitor's rclpy context exists
    try:
        summary = run_scenario(args.scenario, args.controller, Path(args.out), mode=args.mode,
                               speed_up=args.speed_up, time_limit_s=args.time_limit_s,
                               swap_at_s=args.swap_at_s, swap_to=args.swap_to,
                               agent_model=args.agent_model, attempts=max(1, args.attempts),
                               namespace=args.namespace)
    except (ScenarioError, FileExistsError, ValueError, RuntimeError) as exc:
        print(f'run_scenario: {exc}', file=sys.stderr)
        return 2
    print(yaml.safe_dump(summary, sort_keys=False).rstrip())
    return 0 if summary['completed'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
