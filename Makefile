# airground_formation: the two commands a newcomer types are 'make run' and 'make test'.
# Both run 'make setup' first (idempotent: apt packages, .venv, catkin build in .ws/).
SHELL := /bin/bash
.DEFAULT_GOAL := help
.PHONY: help setup run test test-fast bench reproduce clean wheelhouse docker-test

help:
	@echo "make run    - set up, then run the main job (see README)"
	@echo "make test   - set up, then run the whole test suite"
	@echo "make test-fast - the unit tests alone (no ROS graph), for development"
	@echo "make setup  - install dependencies and build (idempotent)"
	@echo "make bench  - run the benchmarks in bench/"
	@echo "make reproduce - regenerate docs/reproduction.md and docs/figures/"
	@echo "make wheelhouse [PLATFORM=debian12|noetic] - download the PyPI pins into .wheelhouse/ (offline set-up)"
	@echo "make docker-test - the whole suite in the Docker image (Debian 12 base), no network"
	@echo "make clean  - remove .venv, .ws and results"

setup:
	@bash scripts/setup.sh

run: setup
	@bash scripts/run.sh

test: setup
	@bash scripts/test.sh

test-fast: setup
	@# one pytest-xdist worker per CPU: the unit tests share no port, file or global state
	@bash -c 'source scripts/env.sh && python -m pytest -c pytest.ini -n auto test/unit'

bench: setup
	@# bench_latency.py last: its JSON line (the loop's latency beside the rospy anchor) ends the output
	@bash -c 'source scripts/env.sh && for b in bench/bench_*.py; do [ "$$b" = bench/bench_latency.py ] || python "$$b" || exit 1; done && python bench/bench_latency.py'

reproduce: setup
	@bash -c 'source scripts/env.sh && python -m airground_formation reproduce --live-json docs/figures/live_section5.json'

wheelhouse:
	@bash scripts/wheelhouse.sh $(or $(PLATFORM),debian12)

docker-test:
	@bash scripts/docker-test.sh

clean:
	rm -rf .venv .ws results
