# The two commands: `make demo` and `make test`. Both build .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-boundscheck bench lint clean env docs chromium

env: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[all,dev]"
	$(BIN)/python -m activecath.cli.warmup   # compile the numba kernels once, at install time
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/activecath compare liu2020

test: $(STAMP) chromium
	$(BIN)/python -m pytest -q
	$(MAKE) --no-print-directory test-boundscheck

# numba checks no array bounds by default: every numba path again with the checks compiled in,
# from a private empty cache (a kernel cached without them must not be loaded), so that an
# index past an array's end fails the run instead of corrupting memory (tests/test_boundscheck.py).
test-boundscheck: $(STAMP)
	@cache=$$(mktemp -d); trap 'rm -rf "$$cache"' EXIT; \
	  NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR="$$cache" $(BIN)/python -m pytest -q -p no:cacheprovider \
	    -m boundscheck tests/test_boundscheck.py

bench: $(STAMP)
	$(BIN)/python -m benchmarks

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

clean:
	rm -rf $(VENV) activecath-report .pytest_cache

# The viewer's browser test and the docs' screenshots need Debian's chromium (playwright's own
# browser download does not work here). Installed when missing; without root or sudo the
# browser test skips and says why.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo "sudo -n" ); \
	  $$SUDO apt-get update -qq && $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null \
	  || echo "chromium could not be installed: the browser test will skip"; }

# The documentation site, strict: any Sphinx warning fails the build.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e ".[dev,docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP) chromium
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"
