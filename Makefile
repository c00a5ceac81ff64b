# prtkit: `make demo` and `make test` are the two commands users need.
# Both create the Python environment (.venv, from requirements.lock) on first use.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out
APT_PACKAGES ?= libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri chromium
JOBS   ?= auto

.PHONY: all demo test bench lock clean sysdeps help viewer

# The web viewer (viewer/, TypeScript + Vite + three.js) is built when missing or out of date.
ifneq ($(wildcard viewer/package.json),)
VIEWER := viewer/dist/index.html
$(VIEWER): viewer/package.json viewer/package-lock.json $(shell find viewer/src viewer/index.html src/prtkit/shaders -type f 2>/dev/null)
	cd viewer && npm ci --no-audit --no-fund --loglevel=error && npm run build
	@touch $@
endif
viewer: $(VIEWER)

all: help

help:
	@echo "make demo   - set up on first use, run the main job on bundled data, write results to $(OUT)/"
	@echo "make test   - set up on first use, run every test"
	@echo "make bench  - run the benchmarks (not part of make test)"
	@echo "make lock   - re-resolve requirements.in into requirements.lock"

$(STAMP): requirements.lock pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "prtkit needs Python >= 3.11 (found " + sys.version.split()[0] + ")")'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# System packages (offscreen GL, browser) are installed when missing; see tools/ensure-apt.sh.
sysdeps:
	@bash tools/ensure-apt.sh $(APT_PACKAGES)

demo: $(STAMP) sysdeps $(VIEWER)
	$(BIN)/python tools/demo.py --out $(OUT)

test: $(STAMP) sysdeps $(VIEWER)
	$(BIN)/python -m pytest -n $(JOBS) -q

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
