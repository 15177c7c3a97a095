"""SimulatorCore without ROS: which controller steers each step of a run."""
from __future__ import annotations

from kcs_sim.simulator_core import SimulatorCore


def _step(core: SimulatorCore, n: int) -> list:
    """Answer each state under every source seen; the (source, step) applied per step."""
    out = []
    for _ in range(n):
        for source in ('pd', 'ddpg'):
            core.submit_command(source, 0.0, core.step_index)
        out.append((core.advance().source, core.step_index - 1))
    return out


def test_the_controller_of_each_step_follows_the_swaps_and_restarts_at_a_reset():
    """A swap at step k: steps 0..k-1 are the old controller's, from k the new one's (its
    answer to state k is applied at step k), as the commands applied say; a reset starts the
    run's history again with the controller it has then."""
    core = SimulatorCore(controller='pd')
    applied = _step(core, 3)
    core.set_controller('ddpg')           # at step 3, before its command is applied
    applied += _step(core, 3)
    assert applied == [('pd', 0), ('pd', 1), ('pd', 2), ('ddpg', 3), ('ddpg', 4), ('ddpg', 5)]
    assert [core.controller_at(k) for k in range(7)] == ['pd'] * 3 + ['ddpg'] * 4
    core.set_controller('pd')
    core.set_controller('ddpg')           # set twice at one step: the last one steers it
    assert core.controller_at(6) == 'ddpg' and core.controller_at(5) == 'ddpg'
    core.reset(core.state_nd)
    assert [core.controller_at(k) for k in (0, 3, 100)] == ['ddpg'] * 3
    core.set_controller('pd')             # at step 0 of the new run
    assert core.controller_at(0) == 'pd' and core.controller_at(50) == 'pd'
