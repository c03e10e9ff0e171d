# Every target sets itself up: the .venv is (re)built from environment.txt when it is
# missing or older than environment.txt / pyproject.toml, and bldc_course is installed into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# JupyterLab refuses to start as root unless told.
ROOT_FLAG := $(shell [ "$$(id -u)" = 0 ] && echo --allow-root)

# The dashboard's address (make app APP_PORT=...).
APP_PORT ?= 8866
APP_NB   := build/app/dashboard.ipynb

.PHONY: all lab course app test lint browser bench study notebooks clean help student grade
all: help

help:
	@echo "make lab     open JupyterLab on notebooks/"
	@echo "make course  run every notebook headless, write HTML under build/"
	@echo "make app     serve the tuning dashboard (Voila) on http://localhost:$(APP_PORT)/"
	@echo "make test    lint (ruff) and the whole test suite, notebooks and browser included"
	@echo "make bench   speed benchmarks (wall time per simulated second)"
	@echo "make student student notebooks (solutions stripped) and autograders under build/"
	@echo "make grade SUBMISSIONS=dir   grade dir/NN_name*.ipynb, write build/grades.csv (FULL=1: full runs)"
	@echo "make study   the 20-seed study of lecture 8's claims (240 runs, about 3.5 min on 2 cores; resumable)"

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

# The dashboard: app/dashboard.py converted to a notebook under build/ and served by Voila
# on localhost (Ctrl-C stops it); it draws the fronts the lectures saved in notebooks/results.
app: $(STAMP)
	@mkdir -p build/app
	@$(VENV)/bin/jupytext --quiet --to ipynb --output $(APP_NB) app/dashboard.py
	@echo "Starting the dashboard at http://localhost:$(APP_PORT)/ (Ctrl-C stops it) ..."
	@BLDC_COURSE_RESULTS="$(CURDIR)/notebooks/results" $(VENV)/bin/voila $(APP_NB) \
	  --no-browser --port=$(APP_PORT) --Voila.ip=127.0.0.1 --Voila.port_retries=0

# The browser tests (tests/test_browser.py) drive Debian's Chromium through Playwright
# (Playwright's own browser download is not used). Installed here when missing; without
# root or sudo this says what to install, and the browser tests skip, saying why.
browser:
	@if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; \
	then :; \
	else \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; \
	  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then SUDO=sudo; \
	  else SUDO=none; fi; \
	  if [ "$$SUDO" = none ] || ! command -v apt-get >/dev/null 2>&1; then \
	    echo "make: Chromium is missing and cannot be installed here (needs root or sudo" \
	         "and apt-get): install the system package (Debian: apt-get install chromium);" \
	         "the browser tests are skipped until then" >&2; \
	  else \
	    echo "Installing Debian's chromium package for the browser tests (apt-get) ..."; \
	    export DEBIAN_FRONTEND=noninteractive; \
	    $$SUDO apt-get install -y -q chromium >/dev/null 2>&1 \
	      || { $$SUDO apt-get update -q >/dev/null && $$SUDO apt-get install -y -q chromium >/dev/null; } \
	      || { echo "make: apt-get install chromium failed" >&2; exit 1; }; \
	  fi; \
	fi

lint: $(STAMP)
	$(VENV)/bin/ruff check bldc_course tests benchmarks notebooks app
	$(VENV)/bin/ruff format --check bldc_course tests benchmarks app

test: lint browser
	$(PY) -m pytest tests

student: $(STAMP)
	$(PY) -m bldc_course._exercises student --out build

grade: $(STAMP)
	@test -n "$(SUBMISSIONS)" || { echo "usage: make grade SUBMISSIONS=dir" >&2; exit 2; }
	$(PY) -m bldc_course._exercises grade "$(SUBMISSIONS)" --csv build/grades.csv $(if $(FULL),--full)

bench: $(STAMP)
	$(PY) benchmarks/run.py --readme

# Lecture 8's claims over 20 seeds: 20 seeds x 2 schemes x 3 readings of f2 x 2 references at
# the paper's budget (10 x 30), on a Dask LocalCluster. The folder is git-ignored; a rerun
# computes only the runs not yet in it. Lecture 8 loads its study.csv when it is there.
study: $(STAMP)
	$(PY) -m bldc_course study notebooks/studies/claims.json --out notebooks/results/claims-study

clean:
	rm -rf build .pytest_cache .ruff_cache notebooks/*.ipynb
