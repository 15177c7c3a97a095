"""kcs_sim: KCS 3-DOF MMG ship model, wind field and manoeuvre checks (no ROS in the cores).

Modules: ``constants`` (particulars, scales, coefficients), ``angles`` (ssa, sat), ``model``
(compiled MMG right-hand side and RK4 stepper), ``wind`` (wind-field core), ``maneuvers``
(IMO turning circle and zig-zag), ``bench`` (speed and accuracy benchmark). Import the
submodule you need; this package file imports only ``interrupt`` (two standard modules), so
the compiled model is only loaded by those who use it.

It installs :func:`kcs_sim.interrupt.record_sigint` before any submodule loads: a Ctrl-C
raises KeyboardInterrupt as Python's default handler does, and is also remembered, since the
model's compiler may swallow that exception (see :mod:`kcs_sim.interrupt`).
"""
from kcs_sim.interrupt import record_sigint

record_sigint()
