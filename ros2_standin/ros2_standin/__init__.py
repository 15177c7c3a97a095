"""A stand-in for ros2cli where ROS 2 comes from PyPI wheels and has no ``ros2`` command.

``frontend`` is the ``ros2`` command (``run``, ``param get/set/list``, ``node list``,
``topic list/echo/hz``, ``daemon``); ``introspect`` discovers the graph; ``daemon`` keeps
one discovered graph alive between calls. ``make setup`` installs it into the venv only where
the real ros2cli is missing; on a full ROS 2 install the real ``ros2`` is used.
"""
