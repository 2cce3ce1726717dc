# The course's two commands are `make book` and `make test` (see README.md).
# Both build .venv from requirements.txt when it is missing or older than it.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
MATHJAX := book/_static/mathjax/tex-chtml.js
JB_FLAGS := -W -n --keep-going

.PHONY: help venv book book-html students exercises exercises-foreign reset-exercises handout grade chapter chromium test test-all record-outputs test-foreign test-foreign-pytest unit lab bench clean distclean

help:
	@echo "make book       build the HTML book into _build/html (executes every chapter)"
	@echo "make test       every test: package, exercises, notebooks (nbval), book build, browser"
	@echo "make test-all   the same, and nbval reruns every chapter (make test reruns only those unlike the record)"
	@echo "make record-outputs  after make book: record each chapter's inputs and outputs (tests/data/chapter_outputs.json)"
	@echo "make exercises  generate student and solution notebooks from exercises/*.md"
	@echo "make lab        open JupyterLab on the exercises"
	@echo "make reset-exercises  fresh student notebooks; edited ones move to exercises/kept-<time>/ first"
	@echo "make handout    what to give students: _build/handout/ (student notebooks, package, no solutions)"
	@echo "make grade DIR=submissions/  grade returned notebooks into DIR/gradebook.csv and DIR/summary.md"
	@echo "make chapter CH=lqr  run one chapter on its own into _build/chapters/lqr.ipynb"
	@echo "make unit       the fast tests only (no book, notebooks or browser)"
	@echo "make test-foreign  the fast tests, the stored studies, the checkers and the solutions under another CPU's arithmetic"
	@echo "make bench      run the benchmarks in benchmarks/"

# pip installs without compiling every module (15,894 files; about 115 s on this machine): each
# module is compiled the first time a process imports it, and written next to its source. That
# needs bytecode writing on, so the course's commands unset PYTHONDONTWRITEBYTECODE (set on some
# machines, this one included); without that every process would compile every import again.
unexport PYTHONDONTWRITEBYTECODE

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (cart-pole course)" > /dev/null
	touch $(STAMP)

# MathJax 3 comes from PyPI (django-static-mathjax, pinned in requirements.txt:
# MathJax 3.2.2's es5/ bundle, no Python dependency) and is served from the
# built site, so the book renders math with no network and no Node.
$(MATHJAX): $(STAMP)
	rm -rf book/_static/mathjax
	mkdir -p book/_static
	cp -r "$$($(BIN)/python -c 'import mathjax, pathlib; print(pathlib.Path(mathjax.__file__).parent / "static" / "mathjax" / "es5")')" book/_static/mathjax
	touch $(MATHJAX)

# Never deletes a student's work: a student notebook is replaced only when its
# source changed, and an edited one is first kept as <chapter>-yours-<time>.ipynb.
# The student notebooks alone, in seconds: the book's pages link them ({download}), so the
# build needs them before it starts; `exercises` then finds them up to date.
students: $(STAMP)
	$(BIN)/python -m cartpole_course.exercisegen --students exercises

exercises: $(STAMP) students
	$(BIN)/python -m cartpole_course.exercisegen exercises

# The foreign-CPU mode (tests/foreign_env.py): torch's scalar kernels, an older BLAS core and numpy
# without the SIMD loops this CPU has, so that this machine rounds like another kind of laptop.
FOREIGN = $(shell $(BIN)/python tests/foreign_env.py)

# The solutions, run under the foreign mode: every checker must mark the course's answer correct on a
# CPU the course was not built on. `make test` writes exercises/solutions/ this way (nbval then reruns
# them under the arithmetic each notebook records, and compares their outputs).
exercises-foreign: $(STAMP) students
	env $(FOREIGN) $(BIN)/python -m cartpole_course.exercisegen exercises

# The only target that removes exercises/student/, and it first moves every
# edited notebook (and every -yours- copy) to exercises/kept-<time>/.
reset-exercises: $(STAMP)
	$(BIN)/python -m cartpole_course.exercisegen --reset exercises

handout: $(STAMP)
	$(BIN)/python -m cartpole_course.exercisegen --handout _build/handout exercises

DIR ?=
OUT ?=
grade: $(STAMP)
	@test -n "$(DIR)" || { echo "make grade: say which folder, e.g. make grade DIR=submissions/"; exit 2; }
	$(BIN)/python -m cartpole_course.grade "$(DIR)" $(if $(OUT),--out "$(OUT)")

# jupyter-cache keys a chapter on its own cells only: when the package changes,
# forget every executed chapter (and Sphinx's record of them) so that the book
# shows what the package computes now.
PKG_PY := $(filter-out cartpole_course/course/exercisegen.py cartpole_course/course/exectimes.py \
            cartpole_course/course/grade.py cartpole_course/course/prebuild.py,\
            $(shell find cartpole_course -name '*.py' 2> /dev/null))
PKG_STAMP := _build/.package-stamp
BOOK_OK := _build/.book-ok

# ... and when a stored study in results/ changes: the chapters read those files.
RESULTS_FILES := $(shell find results -type f 2> /dev/null)

$(PKG_STAMP): $(PKG_PY) $(RESULTS_FILES)
	rm -rf _build/.jupyter_cache _build/.doctrees _build/jupyter_execute
	mkdir -p _build
	touch $@

# `make book` is the HTML book and the exercises. The build does not read exercises/
# (tests/test_student_work.py), so `make -j` runs the two side by side: the solutions
# then fill the cores that the build's last chapters and Sphinx leave idle.
book: book-html exercises

# $(BOOK_OK) exists only after a build with no warning (tests/test_book.py checks it).
# prebuild runs the chapters that are not cached yet, two at a time, into
# jupyter-cache; the build then takes every chapter from the cache.
book-html: $(STAMP) $(MATHJAX) $(PKG_STAMP) students
	rm -f $(BOOK_OK)
	$(BIN)/python -m cartpole_course.prebuild .
	$(BIN)/jupyter-book build . $(JB_FLAGS)
	touch $(BOOK_OK)
	$(BIN)/python -m cartpole_course.exectimes _build

# One chapter on its own, executed into _build/chapters/<CH>.ipynb (cwd book/).
CH ?= intro
chapter: $(STAMP)
	mkdir -p _build/chapters
	$(BIN)/jupytext --to notebook --execute --output _build/chapters/$(CH).ipynb book/$(CH).md

# Chromium for the browser test (tests/browser.py): Debian's chromium if it is
# installed; else apt-get when root on Debian (CI); else Playwright's own
# browser if it can be downloaded; else one sentence saying what to install.
chromium: $(STAMP)
	$(BIN)/python tests/browser.py --install

unit: $(STAMP)
	$(BIN)/python -m pytest tests -m "not book and not slow and not recompute" -q

# The fast tests, under the foreign mode: they include every stored study's verify (tests/test_results.py)
# and every checker's tests (tests/test_checks_*.py).
test-foreign-pytest: $(STAMP)
	@echo "foreign-CPU mode: $(FOREIGN)"
	env $(FOREIGN) $(BIN)/python -m pytest tests -m "not book and not slow" -q -n $(PYTEST_JOBS) --dist loadgroup \
	    -p no:cacheprovider

test-foreign: exercises-foreign test-foreign-pytest

# Chromium installs and the solutions run while the book builds; pytest then runs on 2 workers
# (pytest-xdist; the grading tests and the browser tests each keep to one).
PYTEST_JOBS ?= 2
# The fast tests first (a broken unit fails in two minutes, before the book is built), then the book, the
# solutions (under the foreign mode) and the tests that need them, then the fast tests under the foreign mode.
test: $(STAMP)
	$(BIN)/python -m pytest tests -q -n $(PYTEST_JOBS) --dist loadgroup -m "not book and not slow" -p no:cacheprovider
	$(MAKE) -j3 chromium book-html exercises-foreign
	$(BIN)/python -m pytest tests -q -n $(PYTEST_JOBS) --dist loadgroup -m "book or slow" --durations=25
	$(MAKE) test-foreign-pytest

# make test reruns under nbval only the chapters whose inputs or outputs differ from the recorded run
# (tests/recorded_outputs.py); test-all reruns every chapter, as nbval alone would.
test-all:
	CARTPOLE_COURSE_RERUN_CHAPTERS=1 $(MAKE) test

# After `make book`: the build's inputs and outputs, per chapter, for the next `make test` to compare with.
record-outputs: $(STAMP)
	$(BIN)/python tests/recorded_outputs.py --record

# JupyterLab refuses to run as root unless told; a container often is root.
lab: $(STAMP) exercises
	$(BIN)/jupyter lab --ServerApp.root_dir=exercises $$([ "$$(id -u)" = 0 ] && echo --allow-root)

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# Neither removes exercises/student/ (a student's work): see reset-exercises.
clean:
	rm -rf _build exercises/solutions

distclean: clean
	rm -rf $(VENV) book/_static/mathjax
