# One task runner. `make demo` and `make test` each create (once) and reuse the local virtual environment.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out/demo

.PHONY: demo test test-fast bench lint docs browser clean

$(STAMP): pyproject.toml CMakeLists.txt $(wildcard cpp/*.cpp cpp/*.hpp cpp/*.in)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,dev,docs]"
	touch $(STAMP)

## the main job: the paper's Fig. 5 and Fig. 6, and the Panda pushing on a wall (plots + meshcat HTML)
demo: $(STAMP)
	$(BIN)/defic-arm demo --out $(OUT)

## the whole test suite, notebooks and the headless-browser test included
test: $(STAMP) browser
	$(BIN)/python -m pytest

## the test suite without the slow tests
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow"

bench: $(STAMP)
	$(BIN)/defic-arm bench

lint: $(STAMP)
	$(BIN)/ruff check defic_arm tests
	$(BIN)/ruff format --check defic_arm tests
	$(BIN)/mypy defic_arm

## the reference documentation (Sphinx, offline, warnings as errors): docs/_build/html/index.html
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs docs/_build/html

## Debian's chromium for the browser test (installed only if missing, and only where apt-get may run)
browser:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "chromium missing: the browser test will be skipped (install Debian's chromium to run it)"; fi; \
	fi

clean:
	rm -rf $(VENV) out .pytest_cache
