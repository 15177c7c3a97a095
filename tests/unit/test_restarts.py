"""The one rule of a simulation restart (kcs_recording.bag_io.RestartCounter), which the bag
reader and the recorder both count by."""
from __future__ import annotations


def _state(step: int, t_s: float, x_m: float = 0.0):
    from kcs_interfaces.msg import ShipState
    from kcs_common import messages as m

    s = ShipState(step=step, x_north_m=x_m)
    s.header.stamp = m.seconds_to_stamp(t_s)
    return s


def test_a_reoffer_a_reset_at_step_zero_and_a_clock_going_back_are_told_apart():
    from kcs_recording.bag_io import RestartCounter

    counter = RestartCounter()
    seen = [counter.on_state(s) for s in (
        _state(0, 0.0),                 # the simulator's first state, at the origin
        _state(0, 0.0),                 # re-offered until a controller answers
        _state(0, 0.0, x_m=3220.0),     # the path node's reset to the scenario's start
        _state(1, 5.6, x_m=3230.0),
        _state(2, 11.2, x_m=3240.0),
        _state(0, 0.0, x_m=3220.0),     # `ros2 service call /simulator/reset`: time goes back
        _state(1, 5.6, x_m=3230.0),
    )]
    assert seen == [False, None, True, False, False, True, False]
    assert counter.restarts == 2 and counter.reoffers == 1
