"""kcs_common: the ground package, node plumbing that every other package may import.

Modules: ``node_utils`` (parameter specs and validation, QoS profiles, the node main loop),
``config_io`` (strict YAML loading, errors that name the field), ``messages`` (ship state,
path, clock and odometry conversions, SI units, NED and ENU), ``state`` (the state vector's
layout and check), ``units`` (the prime-II scales L, U_des, L / U_des), ``angles`` (ssa,
saturation, wind direction), ``share`` (installed package data), ``interrupt`` (Ctrl-C that
survives compiled code). It imports no other project package.

Importing the package installs :func:`kcs_common.interrupt.record_sigint` before any
submodule loads: a Ctrl-C raises KeyboardInterrupt as Python's default handler does, and is
also remembered, since numba's compiler may swallow that exception.
"""
from kcs_common.interrupt import record_sigint

record_sigint()
