# Every target creates .venv and installs what it needs on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: test test-fast leaderboard leaderboard-docs reproduce train tune conditioning heldout design bench clean
TUNED  := pd pid smooth+projection smooth+projection+prior sampled sampled+prior
CKPT   := agents/checkpoints
TRAIN  := --scenario case1_random_start --timesteps 3000000 --action-scale 10 --seed 0 --eval-every 250000

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

# torch is pinned (==2.13.0, the CPU wheel on these machines) in pyproject's rl extra
$(VENV)/.dev: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e '.[dev,rl,torchrl,ray]'
	touch $@

# everything, slow tests included (CI runs this)
test: $(VENV)/.dev
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

# the edit loop: skips tests marked slow (long episodes, worker pools, training)
test-fast: $(VENV)/.dev
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q -m "not slow"

leaderboard: $(VENV)/.dev
	$(BIN)/bearing leaderboard --suite default --out $(OUT)/leaderboard

# refresh the committed copy of the default leaderboard
leaderboard-docs: $(VENV)/.dev
	$(BIN)/bearing leaderboard --suite default --out docs/leaderboard

# the paper's Section IV: figures and summary (committed copy in docs/reproduce/)
reproduce: $(VENV)/.dev
	$(BIN)/bearing reproduce --out docs/reproduce

# reproduce the shipped RL checkpoints from seed (4-6 min each on 2 cores; see docs/rl.md)
train: $(VENV)/.dev
	$(BIN)/bearing train --algo ppo --name ppo-mlp --horizon 10 $(TRAIN) --out $(OUT)/train/ppo-mlp
	$(BIN)/bearing train --algo ppo --name ppo-stack4 --frame-stack 4 --horizon 10 $(TRAIN) --out $(OUT)/train/ppo-stack4
	$(BIN)/bearing train --algo ppo --name ppo-mlp-nopos --features no_position --reward-scale 5 --horizon 30 \
	  $(TRAIN) --eval-every 500000 --out $(OUT)/train/ppo-mlp-nopos
	for m in ppo-mlp ppo-stack4 ppo-mlp-nopos; do cp $(OUT)/train/$$m/model.zip $(CKPT)/$$m.zip; \
	  cp $(OUT)/train/$$m/model.json $(CKPT)/$$m.json; cp $(OUT)/train/$$m/learning_curve.png docs/learning_curve_$$m.png; \
	  cp $(OUT)/train/$$m/learning_curve.csv docs/learning_curve_$$m.csv; done

# one procedure, one budget for every analytic entry: gains chosen on the default suite's train split
# (optuna TPE, 40 trials), shipped in baselines/tuned/ and ranked as NAME-tuned (about 1 min each)
tune: $(VENV)/.dev
	for e in $(TUNED); do $(BIN)/bearing tune --entry $$e --suite default --trials 40 || exit 1; done

# the study behind the generator's WellPosed thresholds -> docs/conditioning/ (about 4 min)
conditioning: $(VENV)/.dev
	$(BIN)/python -m benchmark.conditioning --out docs/conditioning

# tuned entries on fresh formations from seeds no command uses -> docs/heldout/ (about 2 min)
heldout: $(VENV)/.dev
	$(BIN)/python -m benchmark.heldout --out docs/heldout

# the sampled law's dead zone, chosen on validation formations -> docs/design/ (about 2 min)
design: $(VENV)/.dev
	$(BIN)/python -m benchmark.design --out docs/design

bench: $(VENV)/.dev
	$(BIN)/pip install -e '.[dev,rl,torchrl,ray,bench]'
	$(BIN)/python speed/bench_env.py --out docs/performance.md

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
