"""`ros2 run kcs_sim disturbance`: the sea (wind, gusts, current, propeller setting) as a node.

Publishes, on simulation time (the node runs on /clock):
- /kcs/sea_state (kcs_interfaces/SeaState, latched): the description the simulator applies (it
  evaluates the gusts and the tide at its own step times, so a lockstep run equals the
  in-process run); sent at start and on every accepted change;
- /kcs/wind (kcs_interfaces/Wind) and /kcs/current (kcs_interfaces/Current): samples of the
  same sea every `publish_period_s`, for the record and for tools.

The sea comes from a named state of ``kcs_sim/sea_states.yaml`` (`sea_state`), or, with
`sea_state` empty, from the other parameters. Every parameter but `publish_period_s` may be
changed at run time (`ros2 param set /disturbance speed_mps 12.0`); a change is validated as a
whole sea state (:mod:`kcs_sim.sea`) and refused with the field named; while `sea_state` names
a state, a change of the parameters it overrides is refused (it would be ignored). A bad start-up value
exits with status 2. `ros2 run kcs_sim wind` (the plain wind node) still exists.
"""
from __future__ import annotations

from kcs_interfaces.msg import Current, SeaState, Wind
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_sim import sea_messages
from kcs_common.angles import wind_from_to_rad
from kcs_common.node_utils import (QOS_LATCHED, ParamSpec, StartupError, declare_parameters,
                                run_node, validate_runtime_change)
from kcs_sim.sea import WIND_LOAD_MODELS, SeaSampler, SeaStateError, sea_from_parameters
from kcs_sim.wind import GUST_MODELS

PARAMS = [
    ParamSpec('sea_state', '', 'Name of a sea state of kcs_sim/sea_states.yaml (empty: the '
              'parameters below; while it names one, `param set` of those is refused)'),
    ParamSpec('wind_model', 'paper', 'Wind load model', choices=WIND_LOAD_MODELS),
    ParamSpec('speed_mps', 0.0, 'Mean wind speed at 10 m [m/s]'),
    ParamSpec('from_direction_deg', 0.0, 'Direction the wind comes FROM, NED, clockwise from '
              'north [deg] (90 = an easterly)'),
    ParamSpec('gust_model', 'none', 'none | gauss_markov | spectrum (NORSOK)',
              choices=GUST_MODELS),
    ParamSpec('gust_std_mps', -1.0, 'Gust standard deviation [m/s] (< 0: not given)'),
    ParamSpec('gust_time_constant_s', 60.0, 'Gauss-Markov correlation time [s]'),
    ParamSpec('direction_std_deg', 0.0, 'Standard deviation of the direction gust [deg]'),
    ParamSpec('seed', 0, 'Seed of the gust process', 0, 2 ** 31 - 1),
    ParamSpec('current_speed_mps', 0.0, 'Mean current speed [m/s]'),
    ParamSpec('current_to_deg', 0.0, 'Direction the current flows TO, NED, clockwise from '
              'north [deg]'),
    ParamSpec('tidal_amplitude_mps', 0.0, 'Tidal sinusoid amplitude [m/s]'),
    ParamSpec('tidal_period_s', 0.0, 'Tidal period [s] (0 = no tide)'),
    ParamSpec('tidal_phase_deg', 0.0, 'Tidal phase at t = 0 [deg]'),
    ParamSpec('propeller_rps', c.PROP_REV_S, 'Propeller revolutions [rev/s] (design 1.925)'),
    ParamSpec('publish_period_s', 1.0, 'Simulation time between wind/current samples [s] '
              '(read-only: the timer is fixed at start)', 0.01, 3600.0, read_only=True),
]


class DisturbanceNode(Node):
    """Publishes the sea state and samples of it; validates every change."""

    def __init__(self) -> None:
        super().__init__('disturbance')
        self._p = declare_parameters(self, PARAMS)
        try:
            self.sea = sea_from_parameters(self._p)
        except SeaStateError as exc:
            raise StartupError(f'invalid sea: {exc}') from None
        self.sampler = SeaSampler(self.sea)
        self.pub_sea = self.create_publisher(SeaState, m.relative(m.TOPIC_SEA_STATE), QOS_LATCHED)
        self.pub_wind = self.create_publisher(Wind, m.relative(m.TOPIC_WIND), QOS_LATCHED)
        self.pub_current = self.create_publisher(Current, m.relative(m.TOPIC_CURRENT), QOS_LATCHED)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._t0 = None
        self._last_t = 0.0
        self._publish_sea()
        self._publish_samples()
        self.create_timer(self._p['publish_period_s'], self._publish_samples)
        self.get_logger().info(f"sea '{self.sea.name or 'custom'}': wind {self.sea.wind.model} "
                               f'{self.sea.wind.speed_mps} m/s from {self.sea.wind.from_deg} '
                               f'deg, current {self.sea.current.speed_mps} m/s to '
                               f'{self.sea.current.to_deg} deg, {self.sea.propeller_rps} rev/s')

    def _time_s(self) -> float:
        t = self.get_clock().now().nanoseconds * 1e-9
        if self._t0 is None:
            self._t0 = t
        self._last_t = max(t - self._t0, self._last_t)
        return self._last_t

    def _publish_sea(self) -> None:
        self.pub_sea.publish(sea_messages.sea_state_msg(self.sea, self.get_clock().now().nanoseconds
                                             * 1e-9))

    def _publish_samples(self) -> None:
        t = self._time_s()
        inp = self.sampler.inputs(t, 0.0)
        stamp_s = self.get_clock().now().nanoseconds * 1e-9
        wind = Wind()
        wind.header.stamp = m.seconds_to_stamp(stamp_s)
        wind.header.frame_id = m.FRAME_NED
        wind.speed_mps = float(inp['wind_speed_nd'] * c.U_DES_MPS)
        wind.from_direction_rad = float(wind_from_to_rad(inp['wind_to_rad']))  # to -> from
        self.pub_wind.publish(wind)
        self.pub_current.publish(sea_messages.current_msg(inp['current_speed_nd'] * c.U_DES_MPS,
                                               inp['current_to_rad'], stamp_s))

    def _validate(self, params) -> SetParametersResult:
        """on-set: each value checked, then the whole sea state; with a named `sea_state`
        the other sea parameters would be ignored, so a change of them is refused."""
        result = validate_runtime_change(self, params)
        if not result.successful:
            return result
        merged = dict(self._p)
        merged.update({p.name: (float(p.value) if isinstance(self._p.get(p.name), float)
                                and isinstance(p.value, int) else p.value) for p in params})
        ignored = sorted(p.name for p in params if p.name != 'sea_state'
                         and merged['sea_state'] and merged[p.name] != self._p[p.name])
        if ignored:
            return SetParametersResult(successful=False, reason=(
                f"refused: {', '.join(ignored)} would be ignored while sea_state is "
                f"'{merged['sea_state']}' (set sea_state to '' first)"))
        try:
            self._pending = sea_from_parameters(merged)
        except SeaStateError as exc:
            return SetParametersResult(successful=False, reason=f'refused: {exc}')
        return SetParametersResult(successful=True)

    def _apply(self, params) -> None:
        for prm in params:
            self._p[prm.name] = prm.value
        self.sea = self._pending
        self.sampler = SeaSampler(self.sea)
        self._publish_sea()
        self._publish_samples()
        self.get_logger().info(f"sea changed: {', '.join(p.name for p in params)}")


def main(args=None) -> int:
    return run_node(DisturbanceNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
