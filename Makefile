PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
MCAP_CHECK := tools/mcap-check

.PHONY: run test lint bench clean mcap-check-deps compiled

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP) compiled
	$(BIN)/blockcopy run configs/demo.yaml

test: $(STAMP) lint mcap-check-deps compiled
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# The live predictor's compiled call (predictor/live_joint.py), compiled once into numba's cache
# here rather than by the first predictor role of a session (seconds; 0.3 s once cached).
compiled: $(STAMP)
	$(BIN)/python -m predictor.live_joint

# Foxglove's MCAP reader (@mcap/core) checks our recordings in the tests; skipped (and those
# checks with it) on a machine without node.
mcap-check-deps:
	@if command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; then \
		cd $(MCAP_CHECK) && npm ci --no-audit --no-fund --loglevel=error; \
	else \
		echo "node/npm not found: the Foxglove reader checks will be skipped"; \
	fi

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info $(MCAP_CHECK)/node_modules
