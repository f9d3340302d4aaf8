# eha-analysis: `make report` and `make test` do everything on a fresh machine.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
# the exact versions the tests ran on: every extra ([all]); `make lock` resolves it again
LOCK    := requirements/all.lock

.PHONY: setup test test-lowest report lab docs lock clean

setup: $(STAMP)

# pip's own progress (a line per package, download bars on a terminal), not silence: the
# first setup downloads some 160 packages
$(STAMP): pyproject.toml $(LOCK)
	@echo "setup: the virtual environment $(VENV) from $(LOCK) (every extra, exact versions)"
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -r $(LOCK)
	@echo "setup: eha-analysis itself (editable, its dependencies are the lock's)"
	$(BIN)/python -m pip install --no-deps -e .
	# byte-compile the package once (an editable install does not), so that a command
	# does not compile it again in every process where PYTHONDONTWRITEBYTECODE is set
	$(BIN)/python -m compileall -q eha_analysis > /dev/null
	$(BIN)/python -m pip check
	touch $(STAMP)
	@echo "setup: done ($$($(BIN)/eha-analysis --version))"

# the layer contracts of pyproject.toml ([tool.importlinter]) first, then the tests
test: setup
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q

# The core at the lowest versions pyproject.toml declares (requirements/lowest.lock: the core,
# [fast] and [test], resolved lowest-direct) in a venv of its own, eha-analysis installed as a user
# would (not editable: the data files too), and a short subset of the tests: the core's
# commands and API (about 300 tests, 90 s here once the compiled model is cached).
LOWEST     := .venv-lowest
CORE_TESTS := tests/test_cli.py tests/test_cli_habits.py tests/test_model.py \
	tests/test_plant.py tests/test_params.py tests/test_scenario.py tests/test_engine.py \
	tests/test_closedloop.py tests/test_linear.py tests/test_theorems.py \
	tests/test_observers.py tests/test_integrator.py tests/test_events.py \
	tests/test_classify.py tests/test_environment.py tests/test_oil.py
test-lowest:
	@echo "test-lowest: the core at its lowest declared versions ($(LOWEST))"
	rm -rf $(LOWEST)
	$(PY) -m venv $(LOWEST)
	$(LOWEST)/bin/python -m pip install --quiet --upgrade pip
	$(LOWEST)/bin/python -m pip install --progress-bar off -r requirements/lowest.lock
	$(LOWEST)/bin/python -m pip install --progress-bar off --no-deps .
	$(LOWEST)/bin/python -m pip check
	$(LOWEST)/bin/eha-analysis --version
	# the tests import the installed package (pytest's own script: the checkout is not on
	# sys.path); EHA_CORE_TESTS: the extras are absent here
	EHA_CORE_TESTS=1 $(LOWEST)/bin/pytest -q -p no:cacheprovider --disable-warnings $(CORE_TESTS)

# REPORT_FLAGS=--notebooks also executes the notebooks (reports/notebooks/*.html)
REPORT_FLAGS ?=
report: setup
	$(BIN)/eha-analysis report --out reports $(REPORT_FLAGS)

# the notebooks' kernel is the venv's python3 (ipykernel's spec under .venv/share/jupyter)
lab: setup
	$(BIN)/jupyter lab --notebook-dir=notebooks

# The reference site (docs/: Sphinx, numpydoc, myst-nb, sphinx-argparse; the [docs] extra)
# into docs/_build/html. -W: a warning fails the build; --keep-going: all of them are listed.
# The notebooks are rendered, not executed (docs/conf.py says why).
docs: setup
	rm -rf docs/_build
	$(BIN)/python -m sphinx -b html -W --keep-going -q docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

# Resolve the lock files again after a change of pyproject.toml's dependencies (with uv,
# installed into the venv; needs the package registry). all.lock keeps the versions it has
# where they still fit; lowest.lock is the core, [fast] and [test] at their lowest declared
# versions, which CI's lowest-versions job (.ci/run) installs.
UV_COMPILE = $(BIN)/uv pip compile pyproject.toml --python-version 3.11.7 \
	--python-platform x86_64-manylinux_2_28 --annotation-style line \
	--custom-compile-command "make lock" -q
lock: setup
	$(BIN)/python -m pip install --quiet uv
	$(UV_COMPILE) --extra all -o $(LOCK)
	$(UV_COMPILE) --extra fast --extra test --resolution lowest-direct -o requirements/lowest.lock

clean:
	rm -rf $(VENV) $(LOWEST) build *.egg-info .pytest_cache
