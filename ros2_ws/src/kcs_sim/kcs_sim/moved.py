"""Entry points that moved to other packages: each says where it went and exits with 2.

Kept so that an old command (``ros2 run kcs_sim recorder``) answers with the new one instead
of "No executable found".
"""
from __future__ import annotations

import sys


def _moved(old: str, new: str) -> None:
    print(f"'ros2 run {old}' moved: run 'ros2 run {new}' (same arguments)", file=sys.stderr)
    sys.exit(2)


def recorder() -> None:
    _moved('kcs_sim recorder', 'kcs_recording recorder')


def replay() -> None:
    _moved('kcs_sim replay', 'kcs_recording replay')


def run_scenario() -> None:
    _moved('kcs_guidance run_scenario', 'kcs_bringup run_scenario')


def compare() -> None:
    _moved('kcs_guidance compare', 'kcs_bringup compare')
