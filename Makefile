# Every target does its own set-up (venv, pinned wheels, colcon build).
.PHONY: setup test test-all demo figures paper bench robustness clean

setup:
	bash scripts/setup.sh

test:
	bash scripts/test.sh

test-all:
	bash scripts/test.sh -m "slow or not slow"

demo:
	bash scripts/demo.sh

figures:
	bash scripts/figures.sh

bench:
	bash scripts/bench.sh

robustness:
	bash scripts/robustness.sh

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
