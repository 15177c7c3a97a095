# KCS autopilot stack. The two commands of the README:
#   make demo   the main job: PD-ILOS vs DDPG through the ROS 2 graph, recorded and compared
#   make test   the test suite (headless)
#   make test-fast   the unit tier without its slow tests (about a minute)
# Both run the idempotent set-up first (venv, pinned wheels, colcon build).
SHELL := /bin/bash
.DEFAULT_GOAL := help
.PHONY: help setup test test-fast demo bench clean

help:
	@echo "make demo   - run the main job (comparison PD-ILOS vs DDPG, recorded to runs/)"
	@echo "make test   - set up if needed, build, run the test suite (every tier: unit, nodes, graph)"
	@echo "make test-fast - the unit tier without the tests marked slow (about a minute)"
	@echo "make setup  - only the set-up (venv, pinned dependencies, colcon build)"
	@echo "make bench  - the speed benchmarks (simulator, training)"

setup:
	@bash tools/setup.sh

test: setup
	@bash tools/run_tests.sh

test-fast: setup
	@bash tools/run_tests.sh tests/unit -m "not slow"

demo: setup
	@bash tools/demo.sh

bench: setup
	@bash tools/bench.sh

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .cache/stamps/colcon-build
