# Two commands on a fresh machine: `make test` and `make pipeline` (`make pipeline-voided`: the
# variant with a voided and a sleeved bushing).
# Each creates .venv and installs the project (editable, with test extras) on first use, and
# compiles mbsim's kernels ahead of time (`make kernels`: again only when their sources changed;
# without a C compiler they stay just-in-time compiled, with the same results).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
BUSHINGS := $(wildcard data/bushings/*.toml)
CURVES_DIR := results/curves
TABLES := $(patsubst data/bushings/%.toml,$(CURVES_DIR)/%/table.json,$(BUSHINGS))

.DEFAULT_GOAL := help

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP) ## create .venv and install the project

kernels: $(STAMP) ## compile mbsim's kernels ahead of time (only if their sources changed since)
	$(BIN)/python -m mbsim.kernels.build --if-stale

# pip compiles an installed package's bytecode, not an editable install's: without this, every
# command compiles the project's sources again wherever PYTHONDONTWRITEBYTECODE is set (0.1-0.2 s)
bytecode: $(STAMP) ## compile the project's Python sources to bytecode (only the changed ones)
	$(BIN)/python -m compileall -q -j 0 bushride fecharac mbsim pipeline

test: kernels bytecode ## run the test suite
	$(BIN)/python -m pytest -q

test-e2e: kernels bytecode ## only the whole-pipeline tests (quick study, Dask cluster; also in make test)
	$(BIN)/python -m pytest -q -m e2e

pipeline: kernels bytecode ## the main job: FE curves -> stiffness tables -> rides -> sensitivities -> results/report.md
	$(BIN)/python -m pipeline run data/pipeline.toml --out results/

pipeline-voided: kernels bytecode ## the same study with a voided RB1 and a sleeved RB3 (data/pipeline_voided.toml) -> results/voided/report.md
	$(BIN)/python -m pipeline run data/pipeline_voided.toml --out results/voided/

curves: $(TABLES) ## FE curves, plots and fitted tables of every bushing in data/bushings/ into results/curves/

# One real target per bushing: rerun only when its file changed.
$(CURVES_DIR)/%/table.json: data/bushings/%.toml | $(STAMP)
	$(BIN)/python -m fecharac curves $< --out $(@D) --plot
	$(BIN)/python -m fecharac fit $(@D) --out $@

benchmarks: kernels bytecode ## run the performance benchmarks (not part of the tests)
	$(BIN)/python benchmarks/fe_bushing.py
	$(BIN)/python benchmarks/mbsim_chain.py
	$(BIN)/python benchmarks/ride.py

clean: ## remove results/ (keeps .venv)
	rm -rf results

help: ## list the targets
	@grep -E '^[a-z0-9-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | expand -t 17

.PHONY: venv kernels bytecode test test-e2e pipeline pipeline-voided curves benchmarks clean help
