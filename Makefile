# eha-analysis: `make report` and `make test` do everything on a fresh machine.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
# the exact versions the tests ran on: every extra ([all]); `make lock` resolves it again
LOCK    := requirements/all.lock

.PHONY: setup test report lab lock clean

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

# REPORT_FLAGS=--notebooks also executes the notebooks (reports/notebooks/*.html)
REPORT_FLAGS ?=
report: setup
	$(BIN)/eha-analysis report --out reports $(REPORT_FLAGS)

# the notebooks' kernel is the venv's python3 (ipykernel's spec under .venv/share/jupyter)
lab: setup
	$(BIN)/jupyter lab --notebook-dir=notebooks

# Resolve the lock files again after a change of pyproject.toml's dependencies (with uv,
# installed into the venv; needs the package registry). all.lock keeps the versions it has
# where they still fit; lowest.lock is the core and [test] at their lowest declared
# versions, which CI's lowest-versions job (.ci/run) installs.
UV_COMPILE = $(BIN)/uv pip compile pyproject.toml --python-version 3.11.7 \
	--python-platform x86_64-manylinux_2_28 --annotation-style line \
	--custom-compile-command "make lock" -q
lock: setup
	$(BIN)/python -m pip install --quiet uv
	$(UV_COMPILE) --extra all -o $(LOCK)
	$(UV_COMPILE) --extra test --resolution lowest-direct -o requirements/lowest.lock

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
