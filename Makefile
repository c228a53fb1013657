# AnyTeleop on ROS 2 - the two commands:
#   make demo   run the main job on its embedded default input (sets everything up first)
#   make test   run all tests and the linter (sets everything up first)
# Both run scripts/setup.sh, which is idempotent (seconds when nothing changed).

VENV      := .venv
PY        := $(VENV)/bin/python
INPUT     ?= synthetic
GRAPH_synthetic := config/graphs/demo.yaml
GRAPH_video     := config/graphs/demo_video.yaml
GRAPH_webcam    := config/graphs/webcam_rgb.yaml
GRAPH_realsense := config/graphs/realsense_rgbd.yaml
GRAPH     ?= $(GRAPH_$(INPUT))
# s of teleoperation once the pipeline is up (the first run renders the synthetic operator first)
DURATION  ?= 60
ARGS      ?=
PYTEST_ARGS ?=
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: setup demo test lint bench colcon clean

setup:
	@bash scripts/setup.sh

demo: setup
	@test -n "$(GRAPH)" || { echo "unknown INPUT=$(INPUT): synthetic, video, webcam or realsense"; exit 2; }
	$(VENV)/bin/anyteleop launch $(GRAPH) duration:=$(DURATION) $(ARGS) --duration $$(( $(DURATION) + 900 ))

test: setup
	$(VENV)/bin/ruff check .
	$(PY) -m pytest $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check .

# benchmarks (not part of make test): each writes results/bench_<area>.json
bench: setup
	@mkdir -p results
	@for b in test/bench/bench_*.py; do \
	  n=$$(basename $$b .py); echo "== $$n"; \
	  $(PY) $$b --json results/$$n.json || exit 1; \
	done

# build the workspace the ROS way (see README "colcon")
colcon: setup
	. $(VENV)/bin/activate && AMENT_PREFIX_PATH=$$VIRTUAL_ENV CMAKE_PREFIX_PATH=$$VIRTUAL_ENV \
	  colcon build --base-paths . --cmake-args -DPython3_EXECUTABLE=$$VIRTUAL_ENV/bin/python -DBUILD_TESTING=OFF

clean:
	rm -rf build install log results
