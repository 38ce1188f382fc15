# Every target creates .venv and installs what it needs on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: check test test-slow lint format leaderboard smoke leaderboard-docs stability confirm reproduce train train-marl ablations search tune conditioning heldout design rl-report faithful-step time-to-competence time-to-competence-change \
        sampled-law \
        bad-input bench bench-full bench-cold clean
CKPT   := agents/checkpoints

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

# constraints.txt pins torch to the CPU wheel these machines carry (pyproject's extras accept any torch >= 2.3)
PIP    := $(BIN)/pip install -c constraints.txt
$(VENV)/.dev: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e '.[dev,rl,torchrl,ray,rllib,benchmarl]'
	$(BIN)/pip install --no-deps 'benchmarl==1.5.2'  # its torchvision requirement is unused here (pyproject)
	$(BIN)/bearing warmup  # compile the kernels once for this machine (numba's cache)
	touch $@

# two processes at a time on the 2 cores (make -j2 below): each keeps to one torch thread, and OpenMP threads wait
# passively instead of spinning for the core the other process needs (docs/rl.md measures it); the checkpoints are
# the same either way
ONE_CORE := OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE

# the edit loop: lint and the unit tier (no subprocesses, browser or other libraries' runners; the PettingZoo suite on
# one scenario per track and dimension): every test neither slow nor integration (tests/conftest.py). Two xdist
# workers share the 2 cores, so OpenMP threads wait passively instead of spinning for a core the other worker needs
# (the numbers are the same: the wait policy changes no arithmetic)
check: $(VENV)/.dev
	$(BIN)/ruff check .
	OMP_WAIT_POLICY=PASSIVE $(BIN)/python -m pytest -n 2 --dist loadgroup -q -m "not slow and not integration"

# the README's test command: every test not marked slow (long episodes, worker pools, training, Ray), the unit tier
# and the integration tier
test: $(VENV)/.dev
	OMP_WAIT_POLICY=PASSIVE $(BIN)/python -m pytest -n 2 --dist loadgroup -q -m "not slow" --durations=5

# the tests marked slow (CI runs `make test` and then this); those marked alone (a local Ray, cold
# compiles in subprocesses) run in a process of their own: beside other tests on 2 cores they are much slower
test-slow: $(VENV)/.dev
	OMP_WAIT_POLICY=PASSIVE $(BIN)/python -m pytest -n 2 --dist loadgroup -q -m "slow and not alone" --durations=5
	$(BIN)/python -m pytest -p no:xdist -q -m alone --durations=5

leaderboard: $(VENV)/.dev
	$(BIN)/bearing leaderboard --suite default --out $(OUT)/leaderboard

# a first result: every entry on the smoke suite (two short scenarios) -> results/smoke/
smoke: $(VENV)/.dev
	$(BIN)/bearing leaderboard --suite smoke --out $(OUT)/smoke

# refresh the committed copy of the default leaderboard
leaderboard-docs: $(VENV)/.dev
	$(BIN)/bearing leaderboard --suite default --out docs/leaderboard

# the leaderboard again on a disjoint second draw of test episodes (the first: the committed page's): rank stability
# per track -> docs/stability/
stability: $(VENV)/.dev
	$(BIN)/bearing stability --suite default --first docs/leaderboard --out docs/stability

# every entry once on the confirmation set (registry.CONFIRMATION_SEEDS: formations nothing tunes, trains or selects
# on), its rank there beside its test-track rank (the committed page's) -> docs/confirm/
confirm: $(VENV)/.dev
	$(BIN)/bearing stability --confirmation --suite default --first docs/leaderboard --out docs/confirm

# ruff (rule set in pyproject.toml, import order included) and ruff's formatter on the code, mypy on the public API
# (bearing_env's package surface); `make format` rewrites the files the format check names
lint: $(VENV)/.dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

format: $(VENV)/.dev
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# studies/: the work behind the benchmark's choices, not shipped in the wheel
# the paper's Section IV: figures and summary (committed copy in docs/reproduce/)
reproduce: $(VENV)/.dev
	$(BIN)/python -m studies.reproduce --out docs/reproduce

# the shipped RL entries, each trained with 5 seeds on the default suite's distribution train split (2-D:
# default+2d+sampled, 3-D: default+3d), one world per formation, with the actuator's whole range (--action-bound
# reach: a residual's correction keeps |a| <= 1), checkpoints selected on validation seeds by the leaderboard's
# metric; two runs at a time (one core each): (docs/rl.md). `make -j1 train` runs one at a time.
SEEDS  := 0-4
RUNS    = $(shell $(PYTHON) -S -m agents.recipe)  # agents/recipe.py: the recipe and the shipped runs, declared once
train: $(VENV)/.dev
	$(MAKE) -j2 $(addprefix $(OUT)/train/,$(addsuffix /seeds.json,$(RUNS)))
	$(BIN)/python -m agents.ship $(OUT)/train $(RUNS)

$(OUT)/train/%/seeds.json: | $(VENV)/.dev
	$(ONE_CORE) $(BIN)/bearing train --run $* --seeds $(SEEDS) --no-progress --out $(OUT)/train/$*

# the ablations of docs/rl.md (agents.recipe.ABLATIONS: the from-scratch protocol's, and the residual on
# sampled+prior-tuned that the ship gate refuses), 3 seeds each, two runs at a time; each run's
# seeds.json, curve and learning_curve.png under $(OUT)/ablations/NAME
ABLATION_SEEDS := 0-2
ABLATIONS = $(shell $(PYTHON) -S -m agents.recipe ablations)
ablations: $(VENV)/.dev
	$(MAKE) -j2 $(addprefix $(OUT)/ablations/,$(addsuffix /seeds.json,$(ABLATIONS)))

$(OUT)/ablations/%/seeds.json: | $(VENV)/.dev
	$(ONE_CORE) $(BIN)/bearing train --run $* --seeds $(ABLATION_SEEDS) --no-progress --out $(OUT)/ablations/$*

# the multi-agent entries (agents.marl): MAPPO (critic on the full state, training only) and IPPO through BenchMARL's
# runner, 5 seeds each on the nominal track's train scenario at its control rate, actors selected on validation seeds
# by the leaderboard's metric and shipped as folders of .pt files (rl:mappo, rl:ippo); the two algorithms side by side
MARL_SEEDS := 0-4
train-marl: $(VENV)/.dev
	$(MAKE) -j2 $(OUT)/marl/mappo/seeds.done $(OUT)/marl/ippo/seeds.done
	$(BIN)/python -m agents.marl --ship $(OUT)/marl/mappo $(OUT)/marl/ippo

$(OUT)/marl/%/seeds.done: | $(VENV)/.dev
	TQDM_DISABLE=1 $(ONE_CORE) $(BIN)/python -m agents.marl --algorithm $* --seeds $(MARL_SEEDS) --out $(@D)
	touch $@

# the RL recipe's hyperparameter search (agents.search): optuna TPE, 6 trials x 10^6 steps per dimension from the
# shipped recipe (trial 0), on the train split of make train, validation seeds; two at once,
SEARCH_TRIALS := 6
search: $(VENV)/.dev
	$(MAKE) -j2 $(OUT)/search/d2/search.json $(OUT)/search/d3/search.json
	$(BIN)/python -m agents.search --ship $(OUT)/search/d2/search.json $(OUT)/search/d3/search.json

$(OUT)/search/d%/search.json: | $(VENV)/.dev
	$(ONE_CORE) $(BIN)/bearing train --run ppo-deepsets-d$* --timesteps 1000000 --search $(SEARCH_TRIALS) --no-progress \
	  --out $(@D)

# one procedure, one budget rule for every analytic entry that declares a tuning space (bearing tune --list): gains
# chosen per dimension on the default suite's train split (optuna TPE, from 40 trials doubled until a doubling gains
# < 0.01 decade), shipped in baselines/tuned/ and ranked as NAME-tuned
tune: $(VENV)/.dev
	$(BIN)/bearing tune --all --suite default --no-progress

# the study behind the generator's WellPosed thresholds -> docs/conditioning/
conditioning: $(VENV)/.dev
	$(BIN)/python -m studies.conditioning --out docs/conditioning

# the faithful track's step: the coarsest control period at which the paper's law passes the step-halving
# check -> docs/faithful_step/; then every entry of the faithful track checked on every seed (the default
# board checks the first jobs.STEP_CHECK_SEEDS of each scenario) -> $(OUT)/faithful_step/
faithful-step: $(VENV)/.dev
	$(BIN)/python -m studies.faithful_step --out docs/faithful_step
	$(BIN)/bearing leaderboard --suite default+faithful --step-check all --out $(OUT)/faithful_step

# tuned entries on fresh formations from seeds no command uses -> docs/heldout/
heldout: $(VENV)/.dev
	$(BIN)/python -m studies.heldout --out docs/heldout

# the sampled law's dead zone, chosen on validation formations -> docs/design/
design: $(VENV)/.dev
	$(BIN)/python -m studies.design --out docs/design

# the sampled-time law's results read from docs/leaderboard -> docs/sampled_law/results.md (reruns nothing)
sampled-law: $(VENV)/.dev
	$(BIN)/python -m studies.sampled_law --out docs/sampled_law

# the RL entries' report from the shipped training records and docs/leaderboard -> docs/rl/report.md
rl-report: $(VENV)/.dev
	$(BIN)/python -m studies.rl_report

# every bad input of tests/badinput.py in its own process: refused / silent / traceback / hang / crash
bad-input: $(VENV)/.dev
	$(BIN)/python tests/badinput.py

# the quick bench: the ratios (ours against VMAS, MPE2 and SuperSuit, the faithful rollout against its
# hand-fused limit, RL evaluation, a fresh process's first step) -> $(OUT)/bench/quick.md
bench: $(VENV)/.dev
	$(PIP) -e '.[dev,rl,torchrl,ray,rllib,benchmarl,bench]'
	$(BIN)/python speed/bench_env.py --quick --out $(OUT)/bench/quick.md

# every speed table (the quick bench's at every size, training throughput, rendering, cold starts, the
# step's profile) -> docs/performance.md, each section written as it finishes (the cold and warm
# leaderboards: make bench-cold)
bench-full: $(VENV)/.dev
	$(PIP) -e '.[dev,rl,torchrl,ray,rllib,benchmarl,bench]'
	$(BIN)/python speed/bench_env.py --out docs/performance.md

# time to competence of the shipped from-scratch recipe: make train's learning curves (docs/rl/) against wall
# minutes, beside pd-tuned's and sampled+prior-tuned's on the same validation episodes -> docs/time_to_competence.png
time-to-competence: $(VENV)/.dev
	$(BIN)/python speed/time_to_competence.py --shipped docs/rl --out docs/time_to_competence.png

# ... and before/after a change to the training pipeline: the checkpoints shipped before the encoder change,
# retrained on their train scenarios (2-D and 3-D, 3 seeds, two runs at once; scenarios and worlds read from their
# configs) against their curves (speed/ttc_before/) -> results/time_to_competence_change.png
TTC_STEPS_2D := 1500000
TTC_STEPS_3D := 2000000
time-to-competence-change: $(VENV)/.dev
	$(MAKE) -j2 $(OUT)/ttc/ppo-deepsets-d2/seeds.json $(OUT)/ttc/ppo-deepsets-d3/seeds.json
	$(BIN)/python speed/time_to_competence.py --after $(OUT)/ttc --out $(OUT)/time_to_competence_change.png

$(OUT)/ttc/ppo-deepsets-d%/seeds.json: | $(VENV)/.dev
	$(BIN)/bearing train --action-bound 1 --name ppo-deepsets \
	  $(shell $(BIN)/python speed/time_to_competence.py --train-args ppo-deepsets-d$*) --timesteps $(TTC_STEPS_$*D) --seeds 0-2 --eval-every 200000 \
	  --out $(@D)

# the cold and warm `make leaderboard` (three leaderboards): its section of docs/performance.md
bench-cold: $(VENV)/.dev
	$(BIN)/python speed/bench_cold.py --out docs/performance.md

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
