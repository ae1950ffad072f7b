# tetherdyn: every target sets up .venv on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo paper docs test test-slow lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## The main job: reproduce the paper (figures, Table 2, report.html and report.md in out/paper/).
paper: $(STAMP)
	$(BIN)/tetherdyn paper --out out/paper

## The documentation site (mkdocs-material + mkdocstrings) in site/; the scenario reference regenerated first.
docs: $(STAMP)
	$(BIN)/python -m tetherdyn.paper --update-reference README.md docs/scenarios.md
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -q -d site

## The paper's deployment and retrieval, and stationkeeping at 100 km (results + plots in out/).
demo: $(STAMP)
	mkdir -p out
	$(BIN)/tetherdyn run deploy --out out/deploy.nc --plot out/deploy.png
	$(BIN)/tetherdyn run retrieve --out out/retrieve.nc --plot out/retrieve.png
	$(BIN)/tetherdyn run stationkeep --set initial.length=100km --set run.duration=6h \
		--out out/stationkeep.nc --plot out/stationkeep.png

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

## Lint, type check, import contracts, then the test suite (slow tests excluded).
test: lint
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -q -d /tmp/tetherdyn-site-check
	$(BIN)/python -m pytest -m "not slow" -q --durations=15 -n 2 --dist loadfile; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: set-up failure" >&2; exit 1; fi; exit $$rc

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) out site .pytest_cache build src/*.egg-info
