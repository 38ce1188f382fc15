# Every target creates .venv and installs what it needs on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: test leaderboard bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

# torch is pinned (==2.13.0, the CPU wheel on these machines) in pyproject's rl extra
$(VENV)/.dev: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e '.[dev,rl]'
	touch $@

test: $(VENV)/.dev
	$(BIN)/python -m pytest -n 2 -q

leaderboard: $(VENV)/.dev
	$(BIN)/bearing rollout --scenario paper_case1 --out $(OUT)

bench: $(VENV)/.dev
	$(BIN)/python benchmarks/bench_env.py --out docs/performance.md

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
