"""`ros2 run kcs_sim wind`: a parameterised wind disturbance, published on /kcs/wind.

kcs_interfaces/Wind (speed in m/s, the direction the wind comes FROM in rad, NED) at
`publish_period_s` of simulation time (the node runs on /clock), latched so that a simulator
started later gets the current wind at once. The mean wind and the gusts (none, a seeded
first-order Gauss-Markov process, or a NORSOK spectrum) are :class:`kcs_sim.wind.WindModel`;
the simulator applies the wind with the paper's wind model.
"""
from __future__ import annotations

import math

from kcs_interfaces.msg import Wind
from rclpy.node import Node

from kcs_sim import messages as m
from kcs_sim.node_utils import QOS_LATCHED, ParamSpec, StartupError, declare_parameters, run_node
from kcs_sim.wind import GUST_MODELS, WindModel

PARAMS = [
    ParamSpec('speed_mps', 0.0, 'Mean wind speed [m/s]', 0.0, 100.0, read_only=True),
    ParamSpec('from_direction_deg', 0.0, 'Direction the wind comes FROM, NED, clockwise from '
              'north [deg] (90 = an easterly, blowing west)', -360.0, 360.0, read_only=True),
    ParamSpec('gust_model', 'none', 'none | gauss_markov | spectrum (NORSOK)',
              choices=GUST_MODELS, read_only=True),
    ParamSpec('gust_std_mps', 0.0, 'Standard deviation of the gust speed [m/s] (spectrum: 0 = '
              'the NORSOK level)', 0.0, 50.0, read_only=True),
    ParamSpec('gust_time_constant_s', 60.0, 'Correlation time of the Gauss-Markov gust [s]',
              0.1, 1e5, read_only=True),
    ParamSpec('direction_std_deg', 0.0, 'Standard deviation of the direction gust [deg]',
              0.0, 90.0, read_only=True),
    ParamSpec('seed', 0, 'Seed of the gust process (same seed, same wind)', 0, 2**31 - 1,
              read_only=True),
    ParamSpec('publish_period_s', 1.0, 'Simulation time between messages [s]', 0.01, 3600.0,
              read_only=True),
]


class WindNode(Node):
    """Samples the wind model on a sim-time timer."""

    def __init__(self) -> None:
        super().__init__('wind')
        p = declare_parameters(self, PARAMS)
        gust_std = p['gust_std_mps']
        if p['gust_model'] == 'none' or (p['gust_model'] == 'spectrum' and gust_std == 0.0):
            gust_std = None
        try:
            self.model = WindModel(mean_speed_mps=p['speed_mps'],
                                   from_dir_rad=math.radians(p['from_direction_deg']),
                                   gust_model=p['gust_model'], gust_std_mps=gust_std,
                                   gust_time_constant_s=p['gust_time_constant_s'],
                                   direction_std_rad=math.radians(p['direction_std_deg']),
                                   seed=p['seed'])
        except ValueError as exc:
            raise StartupError(f'invalid wind parameters: {exc}') from None
        self.pub = self.create_publisher(Wind, m.relative(m.TOPIC_WIND), QOS_LATCHED)
        self._t0 = None
        self._publish()   # at once: in lockstep the clock may wait for the wind
        self.create_timer(p['publish_period_s'], self._publish)
        self.get_logger().info(f"wind {p['speed_mps']} m/s from {p['from_direction_deg']} deg, "
                               f"gusts: {p['gust_model']}")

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
