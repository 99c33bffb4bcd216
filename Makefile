# Quick start: `make reproduce` (the main job) and `make test`. Each sets up .venv itself.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv test lint reproduce publish-report clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,dask,gym,control]"
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests examples benchmarks

# The paper: `hosmc reproduce` writes only under $(PAPER_OUT); `publish-report` then copies the report to
# REPRODUCTION.md and its PNG figures to docs/reproduction/, pointing the figure links there.
PAPER_OUT ?= results/paper
FIG_DIR   := docs/reproduction

reproduce: $(STAMP)
	$(VENV)/bin/hosmc reproduce --out $(PAPER_OUT)
	$(MAKE) --no-print-directory publish-report PAPER_OUT=$(PAPER_OUT)

publish-report:
	test -f $(PAPER_OUT)/REPORT.md
	mkdir -p $(FIG_DIR)
	rm -f $(FIG_DIR)/fig*.png
	cp $(PAPER_OUT)/fig*.png $(FIG_DIR)/
	sed -e 's#](\(fig[0-9][0-9]_[A-Za-z0-9_]*\.png\))#]($(FIG_DIR)/\1)#' $(PAPER_OUT)/REPORT.md > REPRODUCTION.md.tmp
	mv REPRODUCTION.md.tmp REPRODUCTION.md

.PHONY: bench bench-quick

# Benchmark suite (benchmarks/, issue 5): writes benchmarks/results.json and BENCHMARKS.md.
bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[bench]"
	$(PY) -m benchmarks.run

bench-quick: $(STAMP)
	$(PY) -m pip install --quiet -e ".[bench]"
	$(PY) -m benchmarks.run --quick

clean:
	rm -rf $(VENV) results build src/*.egg-info
