# `make run`  — set up a fresh machine (venv, CPU torch, ecode) and run the default search
#               (CartPole, ECoDe, paper budget). Pass Hydra overrides with ARGS="env=acrobot seed=1".
# `make test` — set up the same environment, check lint and format (ruff), build the docs, run the test suite.
# `make lint`  — fix what ruff can fix and format the code.
PYTHON ?= python3
VENV ?= .venv
# torch first, pinned: a plain `torch` requirement would pull a multi-GB CUDA build.
TORCH_SPEC ?= torch==2.13.0
ARGS ?=
PYTEST_ARGS ?= -n auto --dist worksteal  # pytest-xdist: one worker per core; idle workers take queued tests

PY := $(VENV)/bin/python
STAMP := $(VENV)/.ecode-installed

.PHONY: install run test lint benchmark clean

$(PY):
	$(PYTHON) -m venv $(VENV)

# --no-compile: pip would byte-compile every module of torch and the others, where a run imports a fraction of
# them and Python compiles those as it first imports them.
$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install -q --no-compile "$(TORCH_SPEC)"
	$(PY) -m pip install -q --no-compile -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(PY) -m ecode.train $(ARGS)

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --quiet --site-dir site
	$(PY) -m pytest -q $(PYTEST_ARGS)

lint: $(STAMP)
	$(PY) -m ruff check --fix .
	$(PY) -m ruff format .

benchmark: $(STAMP)
	$(PY) benchmarks/classic_control.py

clean:
	rm -rf $(VENV) runs multirun outputs .pytest_cache site
