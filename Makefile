# All targets create .venv and install into it with the pinned constraints.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
STAMP := $(VENV)/.installed

.PHONY: install test lint format demo audit reproduce benchmark benchmark-long clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -c constraints.txt torch==2.13.0
	$(PIP) install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m pytest -n 2 -q

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

format: $(STAMP)
	$(PY) -m ruff format .
	$(PY) -m ruff check --fix .

reproduce: $(STAMP)
	$(PY) -m wedge_env.training.reproduce_paper

demo: $(STAMP)
	$(PY) -m wedge_env.training.demo --generalist results/models/gen_jppo_s1

# The task audit: every built-in policy on seeds 0-4 (results/audit/comparison.md), then a fresh
# CMA-ES search of the rule families' ceiling (from their default starts) and the table of every
# rule on seeds 1000-1019, into runs/audit (git-ignored).  The committed audit.md and
# agents/best_known.json: python -m wedge_env.training.audit --out results/audit (results/README.md).
audit: $(STAMP)
	$(PY) -m wedge_env.training.evaluate --policies all --episodes 5 --seed0 0 --out results/audit
	$(PY) -m wedge_env.training.audit --out runs/audit --best-known runs/audit/best_known.json --start default

benchmark: $(STAMP)
	$(PY) -m wedge_env.training.benchmark

# rejax PPO's time to beat the textbooks over 5 seeds, and rejax SAC's (tens of minutes)
benchmark-long: $(STAMP)
	$(PY) -m wedge_env.training.benchmark --beat-seeds 5 --beat-sac

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
