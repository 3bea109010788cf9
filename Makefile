# One command per job:  make run  (set up, then run the team)  |  make test  (set up, then the whole suite)
# Every step of the set-up is skipped when nothing it depends on changed.
SHELL := /bin/bash
VENV := .venv
ACTIVATE := source $(VENV)/bin/activate
PYTEST_ARGS ?=
# The suite runs on this many workers, a test file to each at a time (pytest-xdist); 0 runs it in one process.
TEST_WORKERS ?= 2
RUN_ARGS ?=

.PHONY: setup run test interfaces lock clean

setup:
	@bash tools/setup_env.sh

interfaces: setup

run: setup
	@$(ACTIVATE) && python scripts/run_team.py $(RUN_ARGS)

test: setup
	@$(ACTIVATE) && python -m pytest -n $(TEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

# Regenerate requirements.lock from requirements.in in a throw-away venv.
lock:
	@rm -rf build/lockvenv && python3 -m venv build/lockvenv && build/lockvenv/bin/pip install -q -r requirements.in
	@build/lockvenv/bin/python tools/freeze_lock.py > requirements.lock.tmp \
	  && mv requirements.lock.tmp requirements.lock && rm -rf build/lockvenv

clean:
	rm -rf build $(VENV)
