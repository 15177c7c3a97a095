"""How much one late step changes a run's RMS cross-track error (in process, no graph).

A real-time run applies, at each wall tick, the controller's latest answer: when the answer to
state k comes after the tick, step k applies the answer to state k - 1. This runs the ellipse
in process once per step j with that one step late (`OneLateStep`) and prints, per
controller, the largest, 95th-percentile and median relative change of the RMS cross-track
error against the on-time run. It is why tests/graph/test_namespaced_runs.py and
tests/graph/test_interactive.py check a real-time run against the in-process run with the same steps
late (tests/late_steps.py), and only print its difference from the lockstep run.

    python3 tools/late_step_sensitivity.py [--scenario ellipse_calm] [--every 2]
"""
from __future__ import annotations

import argparse

import numpy as np


class OneLateStep:
    """A controller whose answer at step ``late_step`` is its previous one (one step late)."""

    def __init__(self, inner, late_step: int):
        self.inner, self.late_step = inner, late_step
        self.name = inner.name
        self._k, self._previous_rad = 0, 0.0

    def reset(self, waypoints_L, state_nd) -> None:
        self._k, self._previous_rad = 0, 0.0
        self.inner.reset(waypoints_L, state_nd)

    def act(self, state_nd, dt_nd: float) -> float:
        """The inner answer [rad], except at ``late_step`` (the answer to the state before)."""
        command_rad = self.inner.act(state_nd, dt_nd)
        out = self._previous_rad if self._k == self.late_step else command_rad
        self._previous_rad, self._k = command_rad, self._k + 1
        return out

    @property
    def finished(self) -> bool:
        return self.inner.finished


def main(argv=None) -> int:
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop

    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='ellipse_calm')
    parser.add_argument('--every', type=int, default=2, help='try every N-th step as the late one')
    args = parser.parse_args(argv)
    for name, make in (('pd', PDILOSController), ('ddpg', DDPGController.from_file)):
        ref = run_closed_loop(args.scenario, make())
        rms_ref = ref.metrics['rms_cte_L']
        change = np.array([
            100.0 * (run_closed_loop(args.scenario, OneLateStep(make(), j)).metrics['rms_cte_L']
                     - rms_ref) / rms_ref
            for j in range(1, len(ref.x_L) - 1, max(1, args.every))])
        print(f'{name} on {args.scenario}: RMS {rms_ref:.6f} L on time; one late step: '
              f'|change| max {np.abs(change).max():.2f} %, 95th percentile '
              f'{np.percentile(np.abs(change), 95):.2f} %, median '
              f'{np.median(np.abs(change)):.3f} % ({len(change)} runs)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
