# Quick start: `make reproduce` (the main job) and `make test`. Each sets up .venv itself.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs

.PHONY: venv test test-all test-wheel test-boundscheck lint docs reproduce publish-report publish-underactuated clean

# what `make test` and `make reproduce` need: the package editable, the CLI, the adapters, the test tools
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,dask,gym,control,tune]"
	touch $(STAMP)

venv: $(STAMP)

# ruff, then every test not marked slow, the docstring examples (src/hosmc) and the README's examples;
# on every core (pytest-xdist), a dot per test and the share done, then the ten slowest tests
test: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks docs
	$(PY) -m pytest -m "not slow" -n auto --durations=10

# everything, the slow tests included (a wheel installed in a fresh venv)
test-all: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks docs
	$(PY) -m pytest --durations=10

# the wheel check alone: build, install into a fresh venv, run `hosmc list` and `hosmc reproduce` elsewhere
test-wheel: $(STAMP)
	$(PY) -m pytest -q -m slow tests/test_package.py

# the loop's tests again with numba's bounds checks on (NUMBA_BOUNDSCHECK=1), so that a kernel writing past an
# array it was given fails instead of running on; CI runs it after make test (about 1.5 min)
test-boundscheck: $(STAMP)
	$(PY) -m pytest -q -m slow tests/test_contracts_boundscheck.py

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks docs

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet -e ".[docs]"
	touch $(DOCS_STAMP)

# the HTML API reference from the numpydoc docstrings: docs/_build/html/index.html
docs: $(DOCS_STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "wrote docs/_build/html/index.html"

# The paper: `hosmc reproduce` writes only under $(PAPER_OUT); `publish-report` then copies the report to
# REPRODUCTION.md and its PNG figures to docs/reproduction/, pointing the figure links there.
PAPER_OUT ?= results/paper
FIG_DIR   := docs/reproduction

# The underactuated suite (crane, cart-pole with its cart, double pendulum): `hosmc reproduce --suite
# underactuated` writes only under $(UA_OUT); `publish-underactuated` copies its report to UNDERACTUATED.md
# and its PNG figures to docs/underactuated/.
UA_OUT     ?= results/underactuated
UA_FIG_DIR := docs/underactuated

reproduce: $(STAMP)
	$(VENV)/bin/hosmc reproduce --tuned --out $(PAPER_OUT)
	$(MAKE) --no-print-directory publish-report PAPER_OUT=$(PAPER_OUT)
	$(VENV)/bin/hosmc reproduce --suite underactuated --out $(UA_OUT)
	$(MAKE) --no-print-directory publish-underactuated UA_OUT=$(UA_OUT)

publish-report:
	test -f $(PAPER_OUT)/REPORT.md
	mkdir -p $(FIG_DIR)
	rm -f $(FIG_DIR)/fig*.png
	cp $(PAPER_OUT)/fig*.png $(FIG_DIR)/
	sed -e 's#](\(fig[0-9][0-9]_[A-Za-z0-9_]*\.png\))#]($(FIG_DIR)/\1)#' $(PAPER_OUT)/REPORT.md > REPRODUCTION.md.tmp
	mv REPRODUCTION.md.tmp REPRODUCTION.md

publish-underactuated:
	test -f $(UA_OUT)/REPORT.md
	mkdir -p $(UA_FIG_DIR)
	rm -f $(UA_FIG_DIR)/ua_*.png
	cp $(UA_OUT)/ua_*.png $(UA_FIG_DIR)/
	sed -e 's#](\(ua_[A-Za-z0-9_]*\.png\))#]($(UA_FIG_DIR)/\1)#' $(UA_OUT)/REPORT.md > UNDERACTUATED.md.tmp
	mv UNDERACTUATED.md.tmp UNDERACTUATED.md

.PHONY: bench bench-quick

# Benchmark suite (benchmarks/): writes benchmarks/results.json and BENCHMARKS.md.
bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[bench]"
	$(PY) -m benchmarks.run

bench-quick: $(STAMP)
	$(PY) -m pip install --quiet -e ".[bench]"
	$(PY) -m benchmarks.run --quick

clean:
	rm -rf $(VENV) results build dist docs/_build src/*.egg-info
