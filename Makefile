# Every target creates .venv with the project installed if it is missing, so a
# fresh clone needs only Python 3.11 and pip.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# `make study` writes here; STUDY_FLAGS passes options to `sphch study-all`
# (e.g. STUDY_FLAGS="--workers 4" or "--scheduler tcp://host:8786").
REPORTS     ?= reports
STUDY_FLAGS ?=
# Sweeps parallelise by process; BLAS threads on 1e4-element vectors only add overhead.
export OPENBLAS_NUM_THREADS ?= 1
# Where the environment sets PYTHONDONTWRITEBYTECODE, no process keeps the bytecode it compiles, and each
# one compiles numba, scipy and the rest again as it imports them (about 3 s a start; the tests and
# sweeps start dozens): the recipes here let Python cache it in .venv and __pycache__ as usual.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: study study-full test bench slow clean

# --no-compile: pip byte-compiles every module it installs, most of the install's time;
# Python compiles the few a run imports when it first imports them
$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH (set PYTHON=...)"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e '.[test]'
	touch $(STAMP)

# Computes only the runs the store under $(REPORTS)/store lacks, then rewrites the pages whose
# inputs changed and $(REPORTS)/index.html; `sphch check $(REPORTS)` gates on the results.
study: $(STAMP)
	$(BIN)/sphch study-all --out $(REPORTS) $(STUDY_FLAGS)

# The large tier (--tier large): big boxes, the deepest quenches, the tightest tolerances and the finest
# spacings, hours of CPU; give it a cluster with STUDY_FLAGS="--scheduler tcp://host:8786". Its pages go
# to $(REPORTS)/large, with their own store.
study-full: $(STAMP)
	$(BIN)/sphch study-all --tier large --out $(REPORTS)/large $(STUDY_FLAGS)

# Includes the reduced variant of every study with its gates (tests/test_studies_reduced.py). The
# tests run in TEST_WORKERS processes; those that read the reduced studies share one (pytest-xdist's
# loadgroup), which starts them first: they are the longest part.
TEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow -n $(TEST_WORKERS)

bench: $(STAMP)
	$(BIN)/python -m bench --out reports

clean:
	rm -rf $(VENV) reports/*.html reports/bench* .pytest_cache
