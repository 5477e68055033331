# repro: every target builds .venv itself when needed, so a fresh clone needs nothing else.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
RUNS    ?= 30
WORKERS ?= $(shell nproc 2>/dev/null || echo 2)
TEST_WORKERS ?= $(WORKERS)
CADENCE ?= 60
PROFILE ?= paper
RESULTS ?= results
# the runs per point of the cadence study, as results/ holds them
SWEEP_RUNS ?= 10
SWEEP_CONDITIONS ?= single,allied
CADENCES ?= 15,30,60,120,240
# the crowd studies (docs/crowds.md): their profile and runs per point
CROWD_PROFILE ?= code_pose
CROWD_RUNS ?= 10
# BATCH="--yes" starts a batch of more than a CPU-hour from a script; BATCH="--dry-run" shows it
BATCH ?=
# the audit (docs/results.md, "Audit"): how many saved results to make again, the sample's
# seed, where their runs are kept, and more options (e.g. AUDIT="--predating --profiles paper")
N ?= 3
SEED ?= 0
AUDIT_ROOT ?= runs
AUDIT ?=
# the docs' generated tables (repro report): REPORT=--check changes nothing, exits 1 if stale
REPORT ?=

.DEFAULT_GOAL := help
.PHONY: help venv ode browser test smoke lint bench determinism table1 sweep crowds audit manifest report clean

help: ## list the targets
	@grep -E '^[a-z0-9]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	@# compile numba's cached loops now (one short run in memory), not in the first run
	$(BIN)/python -c "import repro; repro.run(profile='tests/data/quick.toml', condition='allied', seed=0, duration=30)"
	touch $(STAMP)

venv: $(STAMP) ## create .venv and install the package with its dev extra

ode: ## install the ODE library of the reference engine (Debian's libode8; needs root)
	@ldconfig -p | grep -q 'libode\.so\.8' || apt-get install -y -q libode8 \
		|| (apt-get update -q && apt-get install -y -q libode8)

browser: ## install headless Chromium and its driver for the browser test (Debian's chromium, chromium-driver; needs root)
	@(command -v chromium && command -v chromedriver) >/dev/null \
		|| apt-get install -y -q --no-install-recommends chromium chromium-driver \
		|| (apt-get update -q && apt-get install -y -q --no-install-recommends chromium chromium-driver)

test: $(STAMP) ## run the test suite, one pytest worker per core (TEST_WORKERS=nproc)
	$(BIN)/python -m pytest -n $(TEST_WORKERS)

smoke: $(STAMP) ## a check in under a minute: import, a short run and its replay, Table 1 from results/, repro --help
	$(BIN)/python -m benchmarks.smoke

lint: $(STAMP) ## ruff check
	$(BIN)/ruff check repro tests benchmarks

bench: $(STAMP) ## run the benchmarks (physics, training, one full run)
	$(BIN)/python -m benchmarks

determinism: $(STAMP) ## runs made with --jobs 1, 2, 3 beside a busy core, and replayed: the same bytes (quick profile, 24 runs; CHECK="--profile paper --conditions allied --seeds 17": the README's run)
	$(BIN)/python -m benchmarks.determinism $(CHECK)

table1: $(STAMP) ## the paper's Table 1 from results/ (RUNS=30 WORKERS=nproc CADENCE=60 PROFILE=paper RESULTS=results BATCH=--dry-run|--yes)
	$(BIN)/repro table1 --runs $(RUNS) --workers $(WORKERS) --cadence $(CADENCE) --profile $(PROFILE) --results $(RESULTS) $(BATCH)
	@[ $(RUNS) -ge 300 ] || echo "make table1 RUNS=300 runs only the missing seeds: the full table is about 39 CPU-hours (19 h on 2 cores) for the paper profile, resumable (docs/speed.md)"

sweep: $(STAMP) ## the cadence study from results/, resumable (SWEEP_RUNS=10 SWEEP_CONDITIONS=single,allied CADENCES=15,30,60,120,240 PROFILE=paper)
	$(BIN)/repro sweep cadence --values $(CADENCES) --runs $(SWEEP_RUNS) --conditions $(SWEEP_CONDITIONS) --workers $(WORKERS) --profile $(PROFILE) --results $(RESULTS) $(BATCH)

crowds: $(STAMP) ## the crowd, teacher, timing and cadence studies with learning models from results/, resumable (CROWD_PROFILE=code_pose CROWD_RUNS=10; docs/crowds.md)
	$(BIN)/repro sweep users --values 2,4,8 --conditions allied --runs $(CROWD_RUNS) --workers $(WORKERS) --profile $(CROWD_PROFILE) --results $(RESULTS) $(BATCH)
	$(BIN)/repro sweep opposing_users --values 0,1,2 --conditions opposing --set clients.users=4,name=$(CROWD_PROFILE)-crowd4 --runs $(CROWD_RUNS) --workers $(WORKERS) --profile $(CROWD_PROFILE) --results $(RESULTS) $(BATCH)
	$(BIN)/repro sweep epsilon --values 0,0.1,0.2,0.3 --conditions single,allied --runs $(CROWD_RUNS) --workers $(WORKERS) --profile $(CROWD_PROFILE) --results $(RESULTS) $(BATCH)
	$(BIN)/repro sweep cv --values 0,0.5,1 --conditions single,allied --runs $(CROWD_RUNS) --workers $(WORKERS) --profile $(CROWD_PROFILE) --results $(RESULTS) $(BATCH)
	$(BIN)/repro sweep cadence --values $(CADENCES) --conditions single,allied --runs $(CROWD_RUNS) --workers $(WORKERS) --profile $(CROWD_PROFILE) --results $(RESULTS) $(BATCH)

audit: $(STAMP) ## make a seeded sample of N saved results again and compare each, resumable (N=3 SEED=0 AUDIT_ROOT=runs AUDIT="--predating --profiles paper"); exit 1 if one differs
	$(BIN)/repro audit --results $(RESULTS) --sample $(N) --seed $(SEED) --workers $(WORKERS) --root $(AUDIT_ROOT) $(AUDIT)

manifest: $(STAMP) ## list every result under RESULTS with the results-changing commits it predates (results/manifest.csv; needs the git history)
	$(BIN)/repro manifest --results $(RESULTS)

report: $(STAMP) ## remake the tables README.md and docs/*.md quote from results/ (seconds, no run; REPORT=--check: change nothing, exit 1 if one is stale)
	$(BIN)/repro report $(REPORT)

clean: ## remove .venv and caches (never runs/)
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis *.egg-info
