"""kcs_sim: KCS 3-DOF MMG ship model, wind and sea, simulator and disturbance nodes.

Modules: ``constants`` (particulars and MMG coefficients), ``model`` (compiled MMG right-hand
side and RK4 stepper), ``model_reference`` (the same in plain numpy, for the tests), ``wind``
and ``sea`` (disturbance cores), ``sea_messages`` (their messages), ``simulator_core``
(stepping, lockstep, resets), ``maneuvers`` (IMO turning circle and zig-zag), ``bench``
(speed and accuracy). Import the submodule you need: the compiled model is only loaded by
those who use it. The ground package's import installs the Ctrl-C handler first.
"""
import kcs_common  # noqa: F401  (installs kcs_common.interrupt.record_sigint)
