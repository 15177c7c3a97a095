"""`ros2 run kcs_sim simulator`: the KCS ship as a ROS 2 node; it owns simulation time.

Publishes /clock (full-scale seconds), /kcs/state (kcs_interfaces/ShipState, NED, SI) and
/kcs/odom (nav_msgs/Odometry, ENU, map -> base_link); takes /kcs/rudder_command
(kcs_interfaces/RudderCommand) from any number of controllers, obeying the one that the
`controller` parameter names (changeable at run time), /kcs/wind (kcs_interfaces/Wind) and
/kcs/sea_state (kcs_interfaces/SeaState: wind load model, gusts, current, propeller; it takes
precedence over /kcs/wind and is validated on receipt, a bad one refused with the field named).

Modes:
- lockstep: state k is published and advanced only when the active controller answered state k
  (RudderCommand.step == k), or after `command_timeout_s` of wall time (a counted miss, then
  `on_timeout`). Until the active controller answered once, state 0 is re-published without
  counting misses, so controllers may start after the simulator.
- realtime: a wall timer advances one step every `step_period_s / speed_up` with the latest
  command of the active controller (a miss when it is older than `command_timeout_s`).

`~/status` (std_srvs/Trigger) answers with JSON: the last state published (`step`,
`stamp_ns`), whether the node has stopped advancing (`halted`: the path end under `hold` or
`stop`, `max_steps`, the model domain left) and the active controller, so that a scenario
runner can wait until the recorder holds the last state before it stops anything. Setting
`max_steps` at run time to the current step or below halts the node at once (a pause at a
step; run_scenario's time limit is `max_steps` from the start); raising it after such a halt
lets the node run on. `swap_to` and `swap_at_step` schedule a swap: from that step on the node
obeys `swap_to` (it sets its own `controller`), exactly at that step in both modes; a ~/reset
undoes it, and it comes again at its step. At the path end the node follows the status of the
controller that steered that step (`SimulatorCore.controller_at`), unless `finished_topic`
names one.
`wait_for_sources` holds step 0 until each named command source answered it, so that every
controller of a swap run follows it from its first state.

All logic is in :class:`kcs_sim.simulator_core.SimulatorCore`; this file converts.
"""
from __future__ import annotations

import json
import math
import time

from kcs_interfaces.msg import GuidanceStatus, RudderCommand, SeaState, ShipState, Wind
from kcs_interfaces.srv import Reset
from nav_msgs.msg import Odometry
import rclpy.logging
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_sim import sea_messages
from kcs_sim.model import ModelDomainError, initial_state
from kcs_common.node_utils import (QOS_HISTORY, QOS_LATCHED, QOS_STREAM, ParamSpec, StartupError,
                                ThrottledWarnings, declare_parameters, run_node,
                                topic_name_problem, validate_runtime_change)
from kcs_sim.sea import SeaStateError
from kcs_sim.faults import FaultConfig, FaultStage
from kcs_sim.simulator_core import TIMEOUT_POLICIES, SimulatorCore

AT_PATH_END = ('hold', 'stop', 'continue')
STEP_PERIOD_S = 0.3 * c.TIME_SCALE_S          # the paper's decision interval, 0.3 L/U (5.59 s)
INTEGRATION_PERIOD_S = 0.1 * c.TIME_SCALE_S   # RK4 sub-step, 0.1 L/U (1.86 s)


def _source_names(text: str) -> list:
    """The names of a comma-separated list ('pd, ddpg'); '' is none."""
    return [n.strip() for n in text.split(',')] if text.strip() else []


def _sources_problem(text: str):
    """Why ``text`` is not a comma-separated list of source names (None if it is)."""
    if any(not n for n in _source_names(text)):
        return f"must be source names separated by commas, got '{text}' (an empty name)"
    return None


PARAMS = [
    ParamSpec('initial_x_north_m', 0.0, 'Initial position north of the origin (NED) [m] '
              '(read-only: the start of the run; ~/reset moves the ship)', read_only=True),
    ParamSpec('initial_y_east_m', 0.0, 'Initial position east of the origin (NED) [m] '
              '(read-only: the start of the run; ~/reset moves the ship)', read_only=True),
    ParamSpec('initial_heading_rad', 0.0,
              'Initial heading psi, NED, clockwise from north [rad] (read-only: the start of '
              'the run; ~/reset turns the ship)', -2 * math.pi, 2 * math.pi, read_only=True),
    ParamSpec('initial_surge_mps', c.U_DES_MPS,
              'Initial forward speed u (design speed 12.35 m/s = u\' 1) [m/s]; also the speed '
              'of a ~/reset with surge_mps 0 (`param set`: from the next such reset)',
              0.1 * c.U_DES_MPS, 2.0 * c.U_DES_MPS),
    ParamSpec('step_period_s', STEP_PERIOD_S,
              'Simulated time between published states = controller decision period [s]',
              0.01, 600.0, read_only=True),
    ParamSpec('integration_period_s', INTEGRATION_PERIOD_S,
              'Largest RK4 sub-step; step_period_s is split into ceil(step/this) sub-steps [s]',
              0.001, 600.0, read_only=True),
    ParamSpec('mode', 'lockstep', 'lockstep: advance when the controller answered; '
              'realtime: advance on a wall timer', choices=('lockstep', 'realtime'),
              read_only=True),
    ParamSpec('speed_up', 1.0, 'Real-time mode: simulated seconds per wall second', 0.01,
              10000.0),
    ParamSpec('controller', 'pd', 'Source name of the controller to obey (RudderCommand.source)',
              check=lambda v: None if v.strip() else 'must not be empty'),
    ParamSpec('command_timeout_s', 2.0, 'Wall seconds without an answer (lockstep) or a fresh '
              'command (realtime) before a counted miss', 0.001, 3600.0),
    ParamSpec('on_timeout', 'hold', 'On a miss: hold the last command or go amidships (0)',
              choices=TIMEOUT_POLICIES),
    ParamSpec('wind_enabled', True, 'Apply the wind received on /kcs/wind'),
    ParamSpec('require_wind', False, 'Lockstep: stay at step 0 until a wind message arrived '
              '(so that a wind run is windy from its first step)'),
    ParamSpec('require_sea_state', False, 'Lockstep: stay at step 0 until a sea state arrived '
              'on /kcs/sea_state (so that a run is in its sea from its first step)'),
    ParamSpec('wait_for_subscribers', 0, 'Stay at step 0 until /kcs/state has this many '
              'matched subscribers (e.g. the controllers and a recorder), so that nobody misses '
              'the start of a run; in real time also until the active controller answered',
              0, 1000),
    ParamSpec('wait_for_sources', '', 'Stay at step 0 until each of these command sources '
              "(comma-separated, e.g. 'pd,ddpg') answered state 0 of this start or ~/reset, so "
              'that every controller of a swap run follows the run from its first state',
              read_only=True, check=_sources_problem),
    ParamSpec('swap_to', '', 'A scheduled swap: the command source to obey from step '
              "swap_at_step on, as a run-time set of 'controller' would (exact in both modes; "
              'empty = none)', read_only=True,
              check=lambda v: None if v == v.strip() and ',' not in v else
              f"must be one source name, got '{v}'"),
    ParamSpec('swap_at_step', 0, "The step from which swap_to is obeyed: its command is the "
              "answer of swap_to to that step's state (0 = no scheduled swap) [steps]", 0, 10**9,
              read_only=True),
    ParamSpec('start_wait_report_s', 10.0, 'Wall seconds at step 0 (after the start or a '
              '~/reset) before the simulator logs what it still waits for (listeners, wind, sea '
              'state, a first answer, with the publishers matched), then as often again',
              0.1, 3600.0),
    ParamSpec('finished_topic', '', 'The GuidanceStatus topic that says when the path is '
              "finished; empty = that of the controller that steered the step (pd: "
              '/kcs/guidance, ddpg: /kcs/agent/status)', read_only=True,
              check=lambda v: topic_name_problem(v) if v else None),
    ParamSpec('publish_clock', True, 'Publish /clock (global, outside any namespace): with '
              'several namespaced ships in one graph only one simulator should (the ships step '
              'in lockstep on their own state/command handshake, not on /clock)',
              read_only=True),
    ParamSpec('at_path_end', 'hold', 'When the path is finished: hold (no further steps, the '
              'node stays up; ~/reset starts again), stop (no further steps, the node ends), '
              'continue (sail on)', choices=AT_PATH_END),
    ParamSpec('hold_limit_steps', 0, "on_timeout 'hold': hold the last command for at most this "
              'many consecutive misses, then rudder amidships (0 = no limit) [steps]', 0,
              10**6),
    ParamSpec('fault_latency_steps', 0, 'Fault injection: the command answering state k '
              'reaches the ship at step k + this [steps] (docs/faults.md)', 0, 1000,
              read_only=True),
    ParamSpec('fault_drop_probability', 0.0, 'Fault injection: probability that a command is '
              'lost [-]', 0.0, 1.0, read_only=True),
    ParamSpec('fault_seed', 0, 'Fault injection: seed of the drop draws', 0, 2**31 - 1,
              read_only=True),
    ParamSpec('fault_freeze_at_step', -1, 'Fault injection: from this step on no command '
              'arrives, a frozen controller (-1 = never)', -1, 10**9, read_only=True),
    ParamSpec('max_steps', 0, 'Stop advancing after this many steps (0 = no limit; set at '
              'run time at or below the current step: halt now; raised above it, or 0, after '
              'such a halt: run again)', 0, 10**9),
    ParamSpec('publish_odom', True, 'Also publish nav_msgs/Odometry (ENU) on /kcs/odom '
              '(`param set` false: stops from the next step; true: resumes)'),
]


#: Opening of the simulator's last log line: `simulator stopped at step K`.
STEPS_LINE = 'simulator stopped at step'
#: at_path_end=stop: how long the node waits for its publishers' subscribers to acknowledge
#: the last messages before it ends [s].
STOP_ACK_TIMEOUT_S = 10.0
#: the same at a Ctrl-C or SIGTERM: shorter, since NodeProcess.stop and ros2 launch escalate
#: to SIGKILL after about 10 s, and a subscriber that has died never acknowledges [s].
CLOSE_ACK_TIMEOUT_S = 2.0


class SimulatorNode(Node):
    """Thin ROS shell around SimulatorCore."""

    def __init__(self) -> None:
        super().__init__('simulator')
        p = declare_parameters(self, PARAMS)
        self._p = p
        substeps = max(1, math.ceil(p['step_period_s'] / p['integration_period_s'] - 1e-9))
        if p['step_period_s'] / substeps / c.TIME_SCALE_S > 0.2:
            raise StartupError("invalid parameter 'integration_period_s': the RK4 sub-step "
                               'must be <= 0.2 L/U (3.7 s) for accuracy and stability')
        self.core = SimulatorCore(dt_nd=p['step_period_s'] / c.TIME_SCALE_S, substeps=substeps,
                                  controller=p['controller'], on_timeout=p['on_timeout'])
        self.core.wind_enabled = p['wind_enabled']
        self.core.hold_limit_steps = p['hold_limit_steps']
        faults = FaultConfig(p['fault_latency_steps'], p['fault_drop_probability'],
                             p['fault_seed'], p['fault_freeze_at_step'])
        self.core.faults = FaultStage(faults) if faults.active else None
        self.core.reset(self._initial_state())
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._published = None   # (step, stamp_ns) of the last state published
        self._create_topics(p)
        self._path_end_logged = False

        self._halted = False
        self._halted_by_max_steps = False   # a halt that raising max_steps lifts
        self._wait_sources = _source_names(p['wait_for_sources'])   # validated: none empty
        if bool(p['swap_to']) != bool(p['swap_at_step']):
            raise StartupError("invalid parameters 'swap_to' and 'swap_at_step': a scheduled "
                               'swap needs both (a source name and a step >= 1), got '
                               f"'{p['swap_to']}' at step {p['swap_at_step']}")
        self._step0_sources = set()         # sources that answered state 0 of this start
        self._swapped_from = None           # the controller a scheduled swap replaced
        self._wind_seen = False
        self._sea_seen = False
        self._gated = False
        self._warn_throttled = ThrottledWarnings(self.get_logger())
        self._wait_start = time.monotonic()
        self._step0_since = self._wait_start   # wall time this step 0 began (start, ~/reset)
        self._start_reported_at = -math.inf    # wall time of the last 'still at step 0' line
        self._last_command_wall = None
        self._command_wall = {}   # source -> wall time of its latest command
        if p['mode'] == 'lockstep':
            self.create_timer(0.005, self._lockstep_tick)
            self._publish()
        else:
            self._timer = self.create_timer(p['step_period_s'] / p['speed_up'],
                                            self._realtime_tick)
            self._publish()
        self.get_logger().info(
            f"simulator up: mode={p['mode']}, step {p['step_period_s']:.3f} s "
            f"({substeps} RK4 sub-steps), controller '{p['controller']}', at the path end: "
            f"{p['at_path_end']} (status from "
            f"{p['finished_topic'] or 'the controller that steered the step'})")

    # --- helpers ------------------------------------------------------------------------
    def _create_topics(self, p: dict) -> None:
        """The publishers, subscriptions and ~/reset service (node-relative, but for /clock)."""
        # /clock keeps its history as the state does: a recorder whose /clock subscription
        # matched a few steps into a lockstep run still gets the first ticks. Nodes under
        # use_sim_time subscribe volatile (rclpy's time source) and get only new ones.
        self.pub_clock = (self.create_publisher(Clock, m.TOPIC_CLOCK, QOS_HISTORY)
                          if p['publish_clock'] else None)
        self.pub_state = self.create_publisher(ShipState, m.relative(m.TOPIC_STATE),
                                               QOS_HISTORY)
        self.pub_odom = None
        self._set_odom(p['publish_odom'])
        self._sub_command = self.create_subscription(
            RudderCommand, m.relative(m.TOPIC_RUDDER), self._on_command, QOS_STREAM)
        self._sub_wind = self.create_subscription(Wind, m.relative(m.TOPIC_WIND),
                                                  self._on_wind, QOS_LATCHED)
        self._sub_sea = self.create_subscription(SeaState, m.relative(m.TOPIC_SEA_STATE),
                                                 self._on_sea_state, QOS_LATCHED)
        self.create_service(Reset, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/status', self._on_status_request)
        for topic in [p['finished_topic']] if p['finished_topic'] else m.STATUS_TOPICS:
            # The defaults are node-relative (this ship's namespace); a name given is as given.
            self.create_subscription(GuidanceStatus,
                                     topic if p['finished_topic'] else m.relative(topic),
                                     lambda msg, t=topic: self._on_status(msg, t), QOS_STREAM)

    def _initial_state(self, x=None, y=None, psi=None, u=None):
        p = self._p
        return initial_state(
            u_nd=(u if u is not None else p['initial_surge_mps']) / c.U_DES_MPS,
            x_L=(x if x is not None else p['initial_x_north_m']) / c.L_M,
            y_L=(y if y is not None else p['initial_y_east_m']) / c.L_M,
            psi_rad=psi if psi is not None else p['initial_heading_rad'])

    def _set_odom(self, on: bool) -> None:
        """Create (on) or destroy (off) the /kcs/odom publisher."""
        if on and self.pub_odom is None:
            # With history, as /kcs/state: a recorder matched late still gets the first
            # poses (a short namespaced run once had none of its 55 recorded).
            self.pub_odom = self.create_publisher(Odometry, m.relative(m.TOPIC_ODOM),
                                                  QOS_HISTORY)
        elif not on and self.pub_odom is not None:
            self.destroy_publisher(self.pub_odom)
            self.pub_odom = None

    def _publish(self) -> None:
        core = self.core
        t = core.time_s
        if self.pub_clock is not None:
            self.pub_clock.publish(m.clock_msg(t))
        state = m.ship_state_msg(
            core.state_nd, step=core.step_index, time_s=t,
            rudder_command_rad=core.last_applied.rudder_command_rad,
            controller=core.last_applied.source, rejected_commands=core.rejected_commands,
            command_timeouts=core.command_timeouts, wind_speed_mps=core.wind_speed_mps
            if core.wind_enabled else 0.0, wind_from_rad=core.wind_from_rad,
            current_speed_mps=core.current_speed_mps, current_to_rad=core.current_to_rad)
        self.pub_state.publish(state)
        # Counted once published: a signal between the core's step and this publish must not
        # make the node report a state that nobody could receive.
        self._published = (core.step_index, m.stamp_to_ns(state.header.stamp))
        if self.pub_odom is not None:
            self.pub_odom.publish(m.odometry_msg(core.state_nd, t))
        self._wait_start = time.monotonic()

    def _advance(self, timed_out: bool = False, use_latest: bool = False) -> None:
        if self._halted:
            return
        max_steps = self._p['max_steps']
        if max_steps and self.core.step_index >= max_steps:
            self._halted = self._halted_by_max_steps = True
            self.get_logger().info(f'max_steps={max_steps} reached; no further steps')
            return
        try:
            record = self.core.advance(timed_out=timed_out, use_latest=use_latest)
        except ModelDomainError as exc:
            self._halted = True
            self.get_logger().error(f'ship left the model domain, simulation halted '
                                    f'(call ~/reset to restart): {exc}')
            return
        if self.core.step_index == 1:
            self.get_logger().info(f"running: step 0 -> 1 with '{record.source}'")
        if self.core.step_index == self._p['swap_at_step'] and self._p['swap_to']:
            self._scheduled_swap()
        if record.timed_out:
            self._warn_throttled('timeout', f"no answer from controller '{self.core.controller}'"
                                 f' (miss {self.core.command_timeouts}, {record.source})')
        self._publish()

    def _scheduled_swap(self) -> None:
        """At step swap_at_step, before its state is published: obey swap_to from this step on,
        through the 'controller' parameter (its checks, its log, and `param get` tells the
        truth). Refused (swap_to not heard), the run goes on under the old controller."""
        name, before = self._p['swap_to'], self.core.controller
        result = self.set_parameters([Parameter('controller', Parameter.Type.STRING, name)])[0]
        if not result.successful:
            self.get_logger().warning(f"scheduled swap to '{name}' at step "
                                      f'{self.core.step_index} not made: {result.reason}')
        elif before != name:
            self._swapped_from = before

    def _undo_scheduled_swap(self) -> None:
        """At ~/reset: the run starts again as it started, so a scheduled swap made in it
        is undone (and comes again at its step), unless someone has set 'controller' since."""
        before, self._swapped_from = self._swapped_from, None
        if before is None or self.core.controller != self._p['swap_to']:
            return
        result = self.set_parameters([Parameter('controller', Parameter.Type.STRING,
                                                before)])[0]
        if result.successful:
            self.get_logger().info(f"reset: controller back to '{before}'; the scheduled swap "
                                   f"to '{self._p['swap_to']}' comes again at step "
                                   f"{self._p['swap_at_step']}")
        else:
            self.get_logger().warning(f"reset: controller not set back to '{before}' "
                                      f'({result.reason}); it stays '
                                      f"'{self.core.controller}'")

    # --- callbacks ----------------------------------------------------------------------
    def _on_command(self, msg: RudderCommand) -> None:
        verdict = self.core.submit_command(msg.source, msg.rudder_angle_rad, msg.step)
        if not verdict.accepted:
            self._warn_throttled('reject', f'rejected command: {verdict.reason} '
                                 f'(rejected so far: {self.core.rejected_commands})')
            return
        if verdict.saturated:
            self._warn_throttled('sat', f'command {math.degrees(msg.rudder_angle_rad):.1f} deg '
                                 f"from '{msg.source}' saturated at +-35 deg", 10.0)
        self._command_wall[msg.source] = time.monotonic()
        if msg.step == 0 and self.core.step_index == 0:
            self._step0_sources.add(msg.source)
        if msg.source == self.core.controller:
            self._last_command_wall = self._command_wall[msg.source]
        if self._p['mode'] == 'lockstep' and verdict.answers_pending and self._may_start():
            self._advance()

    def _lockstep_tick(self) -> None:
        if self._halted:
            return
        if self.core.answered and self._may_start():
            self._advance()
            return
        waited = time.monotonic() - self._wait_start
        if not self.core.ever_answered or not self._may_start():
            # Nobody answered yet: keep offering the current state, count nothing.
            if waited >= 0.5:
                self._publish()
            self._report_start_wait()
            return
        if waited >= self._p['command_timeout_s']:
            self._advance(timed_out=True)

    def _may_start(self) -> bool:
        """False while step 0 must wait (listeners missing, wind required but not seen)."""
        if self.core.step_index > 0:
            return True
        ready = all(met for met, _ in self._start_conditions())
        if ready and self._p['mode'] == 'realtime':
            # Real time does not wait for answers once running: start the clock only when the
            # active controller is there (it answered state 0 of this start or reset), or the
            # start is all misses.
            ready = self.core.ever_answered
        if ready and self._gated:
            # Listeners that matched last have not seen state 0 yet: offer it once more.
            self._gated = False
            self._publish()
        elif not ready:
            self._gated = True
        return ready

    def _start_conditions(self) -> list:
        """Step 0's conditions as (met, what), checked on every tick at step 0; ``what()`` says
        what an unmet one waits for, in words with the DDS matches (only a report calls it:
        it queries the graph)."""
        p = self._p
        have = self.pub_state.get_subscription_count()
        missing = [n for n in self._wait_sources if n not in self._step0_sources]

        def first_message(sub, what: str) -> str:
            return (f'a first message on {sub.topic_name} '
                    f'(matched publishers: {sub.get_publisher_count()}; {what})')

        return [
            (have >= p['wait_for_subscribers'],
             lambda: f"{have} of {p['wait_for_subscribers']} listeners on "
                     f'{self.pub_state.topic_name} (wait_for_subscribers)'),
            (self._wind_seen or not p['require_wind'],
             lambda: first_message(self._sub_wind, 'require_wind')),
            (self._sea_seen or not p['require_sea_state'],
             lambda: first_message(self._sub_sea, 'require_sea_state')),
            (not missing,
             lambda: f"an answer to state 0 from {', '.join(repr(n) for n in missing)} on "
                     f'{self._sub_command.topic_name} (wait_for_sources)')]

    def _start_wait_reasons(self) -> list:
        """What step 0 still waits for, in words with the DDS matches (empty: nothing)."""
        why = [what() for met, what in self._start_conditions() if not met]
        # Both modes wait for the active controller's first answer (lockstep in its tick).
        if not self.core.ever_answered:
            why.append(f"a first command from '{self.core.controller}' on "
                       f'{self._sub_command.topic_name} '
                       f'(matched publishers: {self._sub_command.get_publisher_count()})')
        return why

    def _report_start_wait(self) -> None:
        """After start_wait_report_s at step 0, say what the start waits for (then as often):
        a start that never comes (a node missing, or two processes that never matched in DDS)
        is then visible in the log, not a silent hang."""
        if self.core.step_index > 0 or self._halted:
            return
        now, period = time.monotonic(), self._p['start_wait_report_s']
        if now - self._step0_since < period or now - self._start_reported_at < period:
            return     # checked on every tick: the graph queries only once per period
        self._start_reported_at = now
        why = self._start_wait_reasons()
        if why:
            self.get_logger().warning(f'still at step 0 after {now - self._step0_since:.0f} s, '
                                      'waiting for: ' + '; '.join(why))

    def _realtime_tick(self) -> None:
        if not self._may_start():
            self._publish()   # offer state 0 until everyone listening is there
            self._report_start_wait()
            return
        last = self._last_command_wall
        stale = last is None or time.monotonic() - last > self._p['command_timeout_s']
        self._advance(timed_out=stale, use_latest=True)

    def _on_status(self, msg: GuidanceStatus, topic: str) -> None:
        # A run ends where its controller says the path is finished; stopping here, not in a
        # slower observer, keeps the run free of extra steps.
        if not self._p['finished_topic'] \
                and topic != m.STATUS_TOPIC_OF.get(self.core.controller_at(msg.step)):
            # Not the status of the controller that steered that step (at a swap, the old
            # one's status of the step before may come after it).
            return
        if not msg.finished or self._path_end_logged or msg.step > self.core.step_index:
            return
        self._path_end_logged = True
        end = self._p['at_path_end']
        what = {'hold': 'no further steps (at_path_end=hold)', 'continue': 'sailing on '
                '(at_path_end=continue)', 'stop': 'no further steps; the simulator ends '
                '(at_path_end=stop)'}[end]
        self.get_logger().info(f'path finished at step {msg.step} '
                               f't = {m.stamp_to_seconds(msg.header.stamp):.1f} s ({topic}): '
                               f'{what}')
        if end != 'continue':
            self._halted = True
        if end == 'stop':
            # Back to the spin first (this callback returns), then end once the last states
            # reached their reliable subscribers.
            self._stop_timer = self.create_timer(0.05, self._end_when_delivered)

    def _end_when_delivered(self) -> None:
        """at_path_end=stop: end the node once its last messages were delivered."""
        self._stop_timer.cancel()
        self._deliver_published(STOP_ACK_TIMEOUT_S)
        self.context.try_shutdown()

    def _deliver_published(self, timeout_s: float) -> None:
        """Wait until every reliable subscriber (a recorder) acknowledged what was published,
        at most ``timeout_s`` [s] for all publishers together: the writers go with the node,
        and a state not yet acknowledged then would be lost."""
        deadline = time.monotonic() + timeout_s
        for pub in (self.pub_state, self.pub_clock, self.pub_odom):
            left_s = max(deadline - time.monotonic(), 0.0)
            if pub is not None and pub.get_subscription_count() > 0 \
                    and not pub.wait_for_all_acked(Duration(nanoseconds=int(left_s * 1e9))):
                self.get_logger().warning(f'{pub.topic_name}: not every subscriber '
                                          f'acknowledged the last messages in '
                                          f'{timeout_s:g} s; ending anyway')

    def _on_sea_state(self, msg: SeaState) -> None:
        try:
            sea = sea_messages.sea_state_from_msg(msg)
        except SeaStateError as exc:
            self._warn_throttled('sea', f'rejected sea state: {exc}')
            return
        self.core.set_sea(sea)
        self._wind_seen = self._sea_seen = True
        self.get_logger().info(f"sea state '{sea.name or 'custom'}' applied from step "
                               f'{self.core.step_index}')

    def _on_wind(self, msg: Wind) -> None:
        if self.core.sea is not None:
            return      # a sea state is applied; its wind samples on /kcs/wind are the record
        if self.core.set_wind(msg.speed_mps, msg.from_direction_rad):
            self._wind_seen = True
        else:
            self._warn_throttled('wind', f'rejected wind message: speed {msg.speed_mps!r} m/s, '
                                 f'from {msg.from_direction_rad!r} rad')

    def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        values = (request.x_north_m, request.y_east_m, request.heading_rad, request.surge_mps)
        if not all(math.isfinite(v) for v in values):
            response.success, response.message = False, f'non-finite reset request {values}'
            return response
        u = request.surge_mps if request.surge_mps > 0.0 else None
        self.core.reset(self._initial_state(request.x_north_m, request.y_east_m,
                                            request.heading_rad, u))
        self._undo_scheduled_swap()
        self._halted = self._halted_by_max_steps = False
        self._step0_sources.clear()
        self._path_end_logged = False
        self._last_command_wall = None
        self._step0_since, self._start_reported_at = time.monotonic(), -math.inf
        self._publish()
        response.success, response.message = True, (
            f'reset to step 0 at ({request.x_north_m:.1f} m N, {request.y_east_m:.1f} m E), '
            f'heading {math.degrees(request.heading_rad):.1f} deg')
        self.get_logger().info(f'reset: {response.message}')
        return response

    def status(self) -> dict:
        """What ``~/status`` answers: the last state published, halted or not, the controller."""
        step, stamp_ns = self._published if self._published is not None else (None, None)
        return {'step': step, 'stamp_ns': stamp_ns, 'halted': self._halted,
                'controller': self.core.controller}

    def _on_status_request(self, request, response):
        response.success, response.message = True, json.dumps(self.status())
        return response

    def close(self) -> None:
        """At shutdown (run_node): the last states delivered (after a Ctrl-C or SIGTERM the
        context is still up), then one line with the step count, which run_scenario reads."""
        if self.context.ok():
            self._deliver_published(CLOSE_ACK_TIMEOUT_S)
        step = self._published[0] if self._published is not None else 0
        # Not the node's own logger: after at_path_end=stop the context is already shut down,
        # and it would also send the line to /rosout through a dead publisher (rcl printed an
        # error). A logger of another name has no /rosout: the console and the log file only.
        rclpy.logging.get_logger(f'{self.get_logger().name}.shutdown').info(
            f'{STEPS_LINE} {step} (states 0..{step} published)')

    def _max_steps_changed(self, max_steps: int) -> None:
        """A new ``max_steps`` at run time: at or below the current step, halt now (before the
        parameter service answers, one executor: whoever set it may at once ask ~/status for
        the last state and find it final); above it (or 0), lift a halt that max_steps made,
        so that a lockstep run can be paused at a step and let run on."""
        step = self.core.step_index
        if max_steps and step >= max_steps:
            if not self._halted:
                self._halted = self._halted_by_max_steps = True
                self.get_logger().info(f'max_steps={max_steps} set at step {step}: no further '
                                       'steps')
        elif self._halted and self._halted_by_max_steps:
            self._halted = self._halted_by_max_steps = False
            self._wait_start = time.monotonic()   # the answer's wait starts now, not at the halt
            self.get_logger().info(f'max_steps={max_steps} set at step {step}: running again')

    def _check_parameters(self, params):
        """on-set: the common validation, then a swap only to a controller that is heard."""
        result = validate_runtime_change(self, params)
        for prm in params:
            if result.successful and prm.name == 'controller' \
                    and prm.value != self.core.controller:
                problem = self.core.controller_problem(prm.value)
                if problem:
                    result.successful, result.reason = False, problem
                    self.get_logger().warning(f"refused controller '{prm.value}': {problem}")
        return result

    def _apply_parameters(self, params) -> None:
        for prm in params:
            self._p[prm.name] = prm.value
            if prm.name == 'controller':
                self.core.set_controller(prm.value)
                # The new controller's latest command counts at once: no miss at a swap.
                self._last_command_wall = self._command_wall.get(prm.value)
                self.get_logger().info(f"now obeying controller '{prm.value}' "
                                       f'(from step {self.core.step_index})')
            elif prm.name == 'on_timeout':
                self.core.on_timeout = prm.value
            elif prm.name == 'wind_enabled':
                self.core.wind_enabled = prm.value
            elif prm.name == 'hold_limit_steps':
                self.core.hold_limit_steps = prm.value
            elif prm.name == 'max_steps':
                self._max_steps_changed(prm.value)
            elif prm.name == 'publish_odom' and prm.value != (self.pub_odom is not None):
                self._set_odom(prm.value)
            elif prm.name == 'speed_up' and self._p['mode'] == 'realtime':
                self._timer.timer_period_ns = int(self._p['step_period_s'] / prm.value * 1e9)
                self._timer.reset()


def main(args=None) -> int:
    return run_node(SimulatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
