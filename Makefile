# Every target sets itself up: the .venv is (re)built from environment.txt when it is
# missing or older than environment.txt / pyproject.toml, and bldc_course is installed into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# JupyterLab refuses to start as root unless told.
ROOT_FLAG := $(shell [ "$$(id -u)" = 0 ] && echo --allow-root)

.PHONY: all lab course test lint bench notebooks clean help student grade
all: help

help:
	@echo "make lab     open JupyterLab on notebooks/"
	@echo "make course  run every notebook headless, write HTML under build/"
	@echo "make test    lint (ruff) and the whole test suite, notebooks included"
	@echo "make bench   speed benchmarks (wall time per simulated second)"
	@echo "make student student notebooks (solutions stripped) and autograders under build/"
	@echo "make grade SUBMISSIONS=dir   grade dir/NN_name*.ipynb, write build/grades.csv (FULL=1: full runs)"

$(STAMP): environment.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt
	$(PY) -m pip install --quiet --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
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

student: $(STAMP)
	$(PY) -m bldc_course._exercises student --out build

grade: $(STAMP)
	@test -n "$(SUBMISSIONS)" || { echo "usage: make grade SUBMISSIONS=dir" >&2; exit 2; }
	$(PY) -m bldc_course._exercises grade "$(SUBMISSIONS)" --csv build/grades.csv $(if $(FULL),--full)

bench: $(STAMP)
	$(PY) benchmarks/run.py --readme

clean:
	rm -rf build .pytest_cache .ruff_cache notebooks/*.ipynb
