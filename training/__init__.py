"""Offline training and evaluation of the learned rudder controllers (no ROS graph).

Run the scripts as modules from the repository root, e.g. ``python -m training.train``;
they import each other as ``training.<module>``.
"""
