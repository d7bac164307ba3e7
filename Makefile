# indoortopo: build, test and CI entry points.  `make help` lists the targets.
#
# Two Python stacks are tested:
#   .venv         PyPI stack: `$(PYTHON) -m venv`, `pip install -e ".[test]"`.
#   .venv-debian  Debian 12 stack: apt packages (scripts/setup-debian.sh) seen
#                 through `/usr/bin/python3 -m venv --system-site-packages`,
#                 plus only what apt lacks (numba, esda, pytest-qgis), installed
#                 with -c constraints/debian12.txt so pip never replaces an apt
#                 package.  The toolkit is NOT pip-installed there: it is used
#                 from the source tree via PYTHONPATH=toolkit.
#
# Variables you may override:  make test-pypi PYTEST_ARGS="-k pyramid -x"
#   PYTHON         interpreter for the PyPI venv          (python3)
#   PYTEST_ARGS    extra pytest arguments for every test-* target
#   TOOLKIT_TESTS  paths for test-pypi / test-debian      (tests/toolkit)
#   PLUGIN_TESTS   paths for test-qgis                    (tests/plugin)
#   HYPOTHESIS_PROFILE  ci (derandomised) or dev           (ci)

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
MAKEFLAGS += --no-builtin-rules

PYTHON ?= python3
DEBIAN_PYTHON := /usr/bin/python3
VENV := .venv
DEBIAN_VENV := .venv-debian
CONSTRAINTS := constraints/debian12.txt
DEBIAN_PIP_PACKAGES := numba esda pytest-qgis==5.0.2
# pytest-qgis registers itself under the entry point name "pytest_qgis"
# (pytest11 group); the pure toolkit run disables it so QGIS is not started.
PYTEST_QGIS_PLUGIN := pytest_qgis

TOOLKIT_TESTS ?= tests/toolkit toolkit/indoortopo
PLUGIN_TESTS ?= tests/plugin
PYTEST_ARGS ?=
# Hypothesis settings profile of the test-* targets (tests/toolkit/conftest.py):
# ci = derandomised, a fixed number of examples, no example database.
HYPOTHESIS_PROFILE ?= ci

export PIP_DISABLE_PIP_VERSION_CHECK := 1
export PIP_NO_INPUT := 1
export PIP_PROGRESS_BAR := off

# PATH without pyenv (shims would otherwise win for `python3` in subprocesses).
DEBIAN_PATH := $(shell printf '%s' "$$PATH" | tr ':' '\n' | grep -v pyenv | paste -sd: -)

# Environment of each stack.  Data/plugin paths inherited from the caller's
# shell (e.g. PROJ_LIB of a wheel) would mix the stacks, so they are reset.
# Numba's on-disk cache is kept per stack, outside the source tree.
PYPI_ENV := env -u PYTHONPATH -u PROJ_LIB -u PROJ_DATA -u GDAL_DATA \
	NUMBA_CACHE_DIR=$(CURDIR)/.cache/numba-pypi
DEBIAN_VARS := PATH="$(DEBIAN_PATH)" PYTHONNOUSERSITE=1 \
	PROJ_DATA=/usr/share/proj NUMBA_CACHE_DIR=$(CURDIR)/.cache/numba-debian
DEBIAN_ENV := env -u PROJ_LIB -u GDAL_DATA $(DEBIAN_VARS) PYTHONPATH=toolkit
# pip must not see toolkit/ (its indoortopo.egg-info from the PyPI venv's
# editable install would look like an installed, unsatisfied distribution).
DEBIAN_PIP_ENV := env -u PROJ_LIB -u GDAL_DATA -u PYTHONPATH $(DEBIAN_VARS)

.PHONY: help venv venv-debian demo test test-pypi test-debian test-qgis qgis-screenshot plugin bench clean distclean

help: ## list the targets
	@echo "usage: make TARGET   (variables: PYTHON, PYTEST_ARGS, TOOLKIT_TESTS, PLUGIN_TESTS)"
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | \
	  awk 'BEGIN {FS = ":.*## "}; {printf "  %-12s %s\n", $$1, $$2}'

# ---------------------------------------------------------------- environments

$(VENV)/.stamp: pyproject.toml
	@if ! $(PYTHON) -c 'import venv, ensurepip' 2>/dev/null; then \
	  if [ -x /usr/bin/apt-get ]; then bash scripts/setup-debian.sh --venv-only; \
	  else echo "$(PYTHON) cannot create venvs (no venv/ensurepip module)" >&2; exit 1; fi; \
	fi
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --upgrade pip
	$(VENV)/bin/python -m pip install -e ".[test]"
	touch $@

$(DEBIAN_VENV)/.stamp: Makefile scripts/setup-debian.sh $(CONSTRAINTS) scripts/check-debian-venv.py
	bash scripts/setup-debian.sh
	test -x $(DEBIAN_VENV)/bin/python || env -u PYTHONPATH $(DEBIAN_PYTHON) -m venv --system-site-packages $(DEBIAN_VENV)
# pyproj looks for PROJ's data in sys.prefix/share/proj, which a venv moves
# away from /usr: link it, so the venv's python works without PROJ_DATA too.
	mkdir -p $(DEBIAN_VENV)/share && ln -sfn /usr/share/proj $(DEBIAN_VENV)/share/proj
	$(DEBIAN_PIP_ENV) $(DEBIAN_VENV)/bin/python -m pip install -c $(CONSTRAINTS) $(DEBIAN_PIP_PACKAGES)
	$(DEBIAN_PIP_ENV) $(DEBIAN_VENV)/bin/python scripts/check-debian-venv.py $(CONSTRAINTS)
	touch $@

venv: $(VENV)/.stamp ## create/update the PyPI venv .venv (re-installs when pyproject.toml changes)

venv-debian: $(DEBIAN_VENV)/.stamp ## apt packages + the Debian venv .venv-debian

# ----------------------------------------------------------------------- usage

demo: $(VENV)/.stamp ## compile the kernels (once), then run the bundled demo with the PyPI venv, writing out/demo
	$(PYPI_ENV) $(VENV)/bin/indoortopo compile
	$(PYPI_ENV) $(VENV)/bin/indoortopo demo -o out/demo

plugin: ## build the QGIS plugin zip (scripts/build_plugin.py)
	$(PYTHON) scripts/build_plugin.py

bench: $(VENV)/.stamp ## run every benchmarks/*.py (not _*.py) with the PyPI venv
	@shopt -s nullglob; files=(); \
	for f in benchmarks/*.py; do case "$${f##*/}" in _*) ;; *) files+=("$$f");; esac; done; \
	if [ $${#files[@]} -eq 0 ]; then echo "bench: no benchmarks/*.py yet"; exit 0; fi; \
	for f in "$${files[@]}"; do echo "== bench: $$f"; $(PYPI_ENV) $(VENV)/bin/python "$$f"; done

# ----------------------------------------------------------------------- tests

test: ## apt packages, then test-pypi, test-debian and test-qgis in that order; fails if any fails
	bash scripts/setup-debian.sh
	@failed=(); logs=$$(mktemp -d); trap 'rm -rf "$$logs"' EXIT; \
	for t in test-pypi test-debian test-qgis; do \
	  echo "==== make $$t"; \
	  $(MAKE) --no-print-directory $$t 2>&1 | tee "$$logs/$$t.log" || failed+=("$$t"); \
	done; \
	echo "==== skips (pytest -ra: [count] test file:line: reason)"; \
	for t in test-pypi test-debian test-qgis; do \
	  summary=$$(grep -E '^=+ .* in [0-9.]+s' "$$logs/$$t.log" | tail -1 | sed -E 's/^=+ //; s/ =+$$//'); \
	  echo "$$t: $${summary:-no pytest summary}"; \
	  grep -E '^SKIPPED' "$$logs/$$t.log" | sed 's/^/    /' || echo "    no skips"; \
	done; \
	if [ $${#failed[@]} -ne 0 ]; then echo "==== FAILED: $${failed[*]}"; exit 1; fi; \
	echo "==== all test targets passed"

test-pypi: $(VENV)/.stamp ## toolkit tests on the PyPI stack
	$(PYPI_ENV) HYPOTHESIS_PROFILE=$(HYPOTHESIS_PROFILE) $(VENV)/bin/python -m pytest $(TOOLKIT_TESTS) $(PYTEST_ARGS)

test-debian: $(DEBIAN_VENV)/.stamp ## toolkit tests on the Debian 12 stack (PYTHONPATH=toolkit)
	$(DEBIAN_ENV) HYPOTHESIS_PROFILE=$(HYPOTHESIS_PROFILE) $(DEBIAN_VENV)/bin/python -m pytest -p no:$(PYTEST_QGIS_PLUGIN) $(TOOLKIT_TESTS) $(PYTEST_ARGS)

# QGIS_CUSTOM_CONFIG_PATH is set for any QGIS started outside pytest-qgis;
# pytest-qgis 5 itself overrides it with <rootdir>/.qgis-settings (gitignored).
test-qgis: $(DEBIAN_VENV)/.stamp ## QGIS plugin tests (headless QGIS 3.22, Debian venv); no tests yet = ok
	@for p in $(PLUGIN_TESTS); do \
	  if [ ! -e "$$p" ]; then echo "test-qgis: $$p does not exist yet -- nothing to test"; exit 0; fi; \
	done; \
	qgis_config=$$(mktemp -d); runtime=$$(mktemp -d); chmod 700 "$$runtime"; \
	trap 'rm -rf "$$qgis_config" "$$runtime"' EXIT; \
	set -x; \
	$(DEBIAN_ENV) QT_QPA_PLATFORM=offscreen QGIS_CUSTOM_CONFIG_PATH="$$qgis_config" \
	  XDG_RUNTIME_DIR="$$runtime" \
	  scripts/run-pytest.sh $(DEBIAN_VENV)/bin/python --qgis_disable_gui $(PLUGIN_TESTS) $(PYTEST_ARGS)

qgis-screenshot: $(DEBIAN_VENV)/.stamp ## re-take docs/qgis_desktop.png: the QGIS desktop test under Xvfb
	INDOORTOPO_UPDATE_SCREENSHOT=1 $(MAKE) --no-print-directory test-qgis \
	  PLUGIN_TESTS=tests/plugin/test_desktop_gui.py

# ------------------------------------------------------------------- cleaning

clean: ## remove outputs and caches (out/, dist/, build/, __pycache__, .pytest_cache, ...)
	rm -rf out dist build .cache .pytest_cache .hypothesis .qgis-settings
	find . \( -path ./.git -o -path ./$(VENV) -o -path ./$(DEBIAN_VENV) \) -prune -o \( -name __pycache__ -o -name '*.egg-info' \) -type d -prune -exec rm -rf {} +
	find . \( -path ./.git -o -path ./$(VENV) -o -path ./$(DEBIAN_VENV) \) -prune -o \( -name '*.nbi' -o -name '*.nbc' \) -type f -exec rm -f {} +

distclean: clean ## clean, and also remove both venvs
	rm -rf $(VENV) $(DEBIAN_VENV)
