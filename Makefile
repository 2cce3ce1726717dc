# The course's two commands are `make book` and `make test` (see README.md).
# Both build .venv from requirements.txt when it is missing or older than it.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
MATHJAX := book/_static/mathjax/tex-chtml.js
JB_FLAGS := -W -n --keep-going

.PHONY: help venv book exercises chapter chromium test unit lab bench clean distclean

help:
	@echo "make book       build the HTML book into _build/html (executes every chapter)"
	@echo "make test       every test: package, exercises, notebooks (nbval), book build, browser"
	@echo "make exercises  generate student and solution notebooks from exercises/*.md"
	@echo "make lab        open JupyterLab on the exercises"
	@echo "make chapter CH=lqr  run one chapter on its own into _build/chapters/lqr.ipynb"
	@echo "make unit       the fast tests only (no book, notebooks or browser)"
	@echo "make bench      run the benchmarks in benchmarks/"

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (cart-pole course)" > /dev/null
	touch $(STAMP)

# MathJax comes from the npm registry (pinned in package-lock.json) and is served
# from the built site, so the book renders math with no network.
$(MATHJAX): package.json package-lock.json
	npm ci --no-audit --no-fund --loglevel=error
	rm -rf book/_static/mathjax
	mkdir -p book/_static
	cp -r node_modules/mathjax/es5 book/_static/mathjax
	touch $(MATHJAX)

exercises: $(STAMP)
	$(BIN)/python -m cartpole_course.exercisegen exercises

# jupyter-cache keys a chapter on its own cells only: when the package changes,
# forget every executed chapter (and Sphinx's record of them) so that the book
# shows what the package computes now.
PKG_PY := $(filter-out cartpole_course/exercisegen.py cartpole_course/exectimes.py,\
            $(shell find cartpole_course -name '*.py' 2> /dev/null))
PKG_STAMP := _build/.package-stamp
BOOK_OK := _build/.book-ok

$(PKG_STAMP): $(PKG_PY)
	rm -rf _build/.jupyter_cache _build/.doctrees _build/jupyter_execute
	mkdir -p _build
	touch $@

# $(BOOK_OK) exists only after a build with no warning (tests/test_book.py checks it).
book: $(STAMP) $(MATHJAX) exercises $(PKG_STAMP)
	rm -f $(BOOK_OK)
	$(BIN)/jupyter-book build . $(JB_FLAGS)
	touch $(BOOK_OK)
	$(BIN)/python -m cartpole_course.exectimes _build

# One chapter on its own, executed into _build/chapters/<CH>.ipynb (cwd book/).
CH ?= intro
chapter: $(STAMP)
	mkdir -p _build/chapters
	$(BIN)/jupytext --to notebook --execute --output _build/chapters/$(CH).ipynb book/$(CH).md

# Debian's chromium, for the browser test; installed when missing (CI runs as root).
chromium:
	@command -v chromium > /dev/null || { \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq chromium > /dev/null; }

unit: $(STAMP)
	$(BIN)/python -m pytest tests -m "not book" -q

test: $(STAMP) chromium book
	$(BIN)/python -m pytest tests -q

lab: $(STAMP) exercises
	$(BIN)/jupyter lab --ServerApp.root_dir=exercises

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf _build exercises/student exercises/solutions

distclean: clean
	rm -rf $(VENV) node_modules book/_static/mathjax
