# Every target sets itself up: the .venv is (re)built from environment.txt when it is
# missing or older than environment.txt / pyproject.toml, and bldc_course is installed into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# JupyterLab refuses to start as root unless told.
ROOT_FLAG := $(shell [ "$$(id -u)" = 0 ] && echo --allow-root)

.PHONY: all lab course test lint bench notebooks clean help
all: help

help:
	@echo "make lab     open JupyterLab on notebooks/"
	@echo "make course  run every notebook headless, write HTML under build/"
	@echo "make test    lint (ruff) and the whole test suite, notebooks included"
	@echo "make bench   speed benchmarks (wall time per simulated second)"

$(STAMP): environment.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt
	$(PY) -m pip install --quiet --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	@echo "Compiling the simulation kernels once (about a minute; numba caches them in ~/.cache/bldc_course)..."
	$(PY) -m bldc_course._notebooks --warm
	@touch $(STAMP)

notebooks: $(STAMP)
	$(VENV)/bin/jupytext --sync --quiet notebooks/[0-9]*.py

lab: notebooks
	cd notebooks && ../$(VENV)/bin/jupyter lab $(ROOT_FLAG)

course: $(STAMP)
	$(PY) -m bldc_course._notebooks --html build

lint: $(STAMP)
	$(VENV)/bin/ruff check bldc_course tests benchmarks notebooks
	$(VENV)/bin/ruff format --check bldc_course tests benchmarks

test: lint
	$(PY) -m pytest tests

bench: $(STAMP)
	$(PY) benchmarks/run.py --readme

clean:
	rm -rf build .pytest_cache .ruff_cache notebooks/*.ipynb
