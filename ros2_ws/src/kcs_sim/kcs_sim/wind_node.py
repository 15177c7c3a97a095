"""`ros2 run kcs_sim wind`: a parameterised wind disturbance, published on /kcs/wind.

kcs_interfaces/Wind (speed in m/s, the direction the wind comes FROM in rad, NED) at
`publish_period_s` of simulation time (the node runs on /clock), latched so that a simulator
started later gets the current wind at once. The mean wind and the gusts (none, a seeded
first-order Gauss-Markov process, or a NORSOK spectrum) are :class:`kcs_sim.wind.WindModel`;
the simulator applies the wind with the paper's wind model. `ros2 param set /wind speed_mps 10.0`
(and the direction and gust parameters) is validated as a whole wind model and published at
once; an invalid value is refused with the field named and changes nothing. `publish_period_s`
is read-only.
"""
from __future__ import annotations

from typing import Optional

from kcs_interfaces.msg import Wind
from rclpy.node import Node

from kcs_common import messages as m
from kcs_common.node_utils import (QOS_LATCHED, ParamSpec, StartupError, declare_parameters,
                                enable_runtime_changes, run_node)
from kcs_sim.wind import GUST_MODELS, wind_model_from_parameters

PARAMS = [
    ParamSpec('speed_mps', 0.0, 'Mean wind speed [m/s] (`param set`: published at once)',
              0.0, 100.0),
    ParamSpec('from_direction_deg', 0.0, 'Direction the wind comes FROM, NED, clockwise from '
              'north [deg] (90 = an easterly, blowing west; `param set`: published at once)',
              -360.0, 360.0),
    ParamSpec('gust_model', 'none', 'none | gauss_markov | spectrum (NORSOK); `param set` '
              'restarts the gust process from its seed', choices=GUST_MODELS),
    ParamSpec('gust_std_mps', 0.0, 'Standard deviation of the gust speed [m/s] (spectrum: 0 = '
              'the NORSOK level)', 0.0, 50.0),
    ParamSpec('gust_time_constant_s', 60.0, 'Correlation time of the Gauss-Markov gust [s]',
              0.1, 1e5),
    ParamSpec('direction_std_deg', 0.0, 'Standard deviation of the direction gust [deg]',
              0.0, 90.0),
    ParamSpec('seed', 0, 'Seed of the gust process (same seed, same wind); `param set` '
              'restarts the gust process with it', 0, 2**31 - 1),
    ParamSpec('publish_period_s', 1.0, 'Simulation time between messages [s] (read-only: the '
              'timer is fixed at start)', 0.01, 3600.0, read_only=True),
]


class WindNode(Node):
    """Samples the wind model on a sim-time timer; `param set` changes the wind at once."""

    def __init__(self) -> None:
        super().__init__('wind')
        p = declare_parameters(self, PARAMS)
        self._p = p
        problem = self._model_problem(p)
        if problem:
            raise StartupError(problem)
        self.model = wind_model_from_parameters(p)
        self.pub = self.create_publisher(Wind, m.relative(m.TOPIC_WIND), QOS_LATCHED)
        self._t0 = None
        self._publish()   # at once: in lockstep the clock may wait for the wind
        self.create_timer(p['publish_period_s'], self._publish)
        enable_runtime_changes(self, self._p, apply=self._apply, check=self._model_problem)
        self.get_logger().info(f"wind {p['speed_mps']} m/s from {p['from_direction_deg']} deg, "
                               f"gusts: {p['gust_model']}")

    @staticmethod
    def _model_problem(values: dict) -> Optional[str]:
        try:
            wind_model_from_parameters(values)
        except ValueError as exc:
            return f'invalid wind parameters: {exc}'
        return None

    def _apply(self, values: dict) -> None:
        """`param set`: a new model (its gust process from its seed), published at once; the
        time keeps running (samples never go back)."""
        self.model = wind_model_from_parameters(values)
        self._publish()
        self.get_logger().info(f"wind changed: {values['speed_mps']} m/s from "
                               f"{values['from_direction_deg']} deg, gusts: "
                               f"{values['gust_model']}")

    def _publish(self) -> None:
        now = self.get_clock().now()
        t_s = now.nanoseconds * 1e-9
        if self._t0 is None:
            self._t0 = t_s
        sample = self.model.sample(max(t_s - self._t0, self.model.time_s))
        msg = Wind()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = m.FRAME_NED
        msg.speed_mps = float(sample.speed_mps)
        msg.from_direction_rad = float(sample.from_dir_rad)
        self.pub.publish(msg)


def main(args=None) -> int:
    return run_node(WindNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
