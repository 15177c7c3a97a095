"""KCS NMPC: a nonlinear model-predictive path follower on the project's MMG model.

Pure cores (CasADi and numpy, no rclpy): ``kcs_nmpc.nmpc`` (configuration, real-time
iteration solver, the in-process controller), ``kcs_nmpc.contour`` (contour error to the
polyline path), ``kcs_nmpc.codegen`` (gcc-compiled CasADi functions, cached), and the
benchmark command ``python -m kcs_nmpc.bench``. Units as in ``kcs_guidance``: lengths in ship
lengths (``_L``), time non-dimensional (``_nd``, in L / U_des), angles in rad.
"""
