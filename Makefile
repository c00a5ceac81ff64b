# prtkit: `make demo` and `make test` are the two commands users need.
# Both create the Python environment (.venv, from requirements.lock) on first use.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out
APT_PACKAGES ?= libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri chromium glslang-tools spirv-tools mesa-vulkan-drivers
JOBS   ?= auto

.PHONY: all demo test lint docs bench lock clean sysdeps help viewer blender-venv blender-addon

# The web viewer (viewer/, TypeScript + Vite + three.js) is built when missing or out of date, into the
# Python package's data folder (src/prtkit/data/viewer), where `prtkit view` finds it.
ifneq ($(wildcard viewer/package.json),)
NODE_MODULES := viewer/node_modules/.package-lock.json
$(NODE_MODULES): viewer/package.json viewer/package-lock.json
	cd viewer && npm ci --no-audit --no-fund --loglevel=error
	@touch $@
VIEWER := src/prtkit/data/viewer/index.html
$(VIEWER): $(NODE_MODULES) $(shell find viewer/src viewer/lib viewer/index.html viewer/vite.config.ts src/prtkit/runtimes/glsl -type f 2>/dev/null)
	cd viewer && npm run build
	@touch $@
VIEWER_LINT := cd viewer && npm run --silent lint
endif
viewer: $(VIEWER)

all: help

help:
	@echo "make demo   - set up on first use, run the main job on bundled data, write results to $(OUT)/"
	@echo "make test   - set up on first use, lint, run every test"
	@echo "make lint   - ruff (lint, format check), mypy, and the viewer's tsc + eslint"
	@echo "make docs   - the API reference (pdoc, from the docstrings) in $(OUT)/api/"
	@echo "make bench  - run the benchmarks (not part of make test)"
	@echo "make lock   - re-resolve requirements.in into requirements.lock"

$(STAMP): requirements.lock pyproject.toml setup.py src/prtkit/geometry/embree_rays.c
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "prtkit needs Python >= 3.11 (found " + sys.version.split()[0] + ")")'
	@bash tools/ensure-apt.sh gcc libc6-dev  # setup.py compiles prtkit's ray loops (geometry/embree_rays.c)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# System packages (offscreen GL, browser) are installed when missing; see tools/ensure-apt.sh.
sysdeps:
	@bash tools/ensure-apt.sh $(APT_PACKAGES)

demo: $(STAMP) sysdeps $(VIEWER)
	$(BIN)/python tools/demo.py --out $(OUT)

# Lint and type checks; `make test` runs them first, so CI enforces them.
lint: $(STAMP) $(NODE_MODULES)
	$(BIN)/ruff check src tests tools benchmarks examples
	$(BIN)/ruff format --check --quiet src tests tools benchmarks examples
	$(BIN)/mypy
	$(VIEWER_LINT)

# The Blender environment (PyPI bpy 5.0.1: Python 3.11, numpy < 2) for tests/test_blender*.py; docs/blender.md.
BLENDER_VENV  := .venv-blender
blender-venv:
	@bash tools/blender_venv.sh $(BLENDER_VENV)

# The Blender extension zip (blender/, with prtkit and its wheels) in $(OUT)/.
blender-addon: $(STAMP)
	$(BIN)/python tools/blender_addon.py --out $(OUT)

test: $(STAMP) sysdeps $(VIEWER) lint blender-venv
	$(BIN)/python -m pytest -n $(JOBS) -q --durations=25

docs: $(STAMP)
	$(BIN)/python tools/api_docs.py --out $(OUT)/api
	@echo "API reference: $(OUT)/api/index.html"

bench: $(STAMP) sysdeps
	$(BIN)/python -m benchmarks --out $(OUT)/bench

lock:
	rm -rf .lockvenv && $(PYTHON) -m venv .lockvenv
	.lockvenv/bin/pip install --quiet -r requirements.in
	{ echo "# Pinned lock of requirements.in (regenerate with: make lock). Installed by the Makefile into .venv."; \
	  .lockvenv/bin/pip freeze --all | grep -v "^pip=="; } > requirements.lock
	rm -rf .lockvenv

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
