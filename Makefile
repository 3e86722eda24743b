# Two commands on a fresh machine: `make reproduce` and `make test` (`make docs`: the site).
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
DOCSTAMP := $(VENV)/.docs-installed
OUT     ?= out
JOBS    ?= 2
# Debian packages the outputs and the browser test use, installed when missing (a fresh machine
# may have no package lists yet: update them once and retry)
APT     = sh -c 'apt-get install -y -q "$$0" || { apt-get update -q && apt-get install -y -q "$$0"; }'

.PHONY: reproduce test bench env clean docs docs-check

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

env: $(STAMP)

reproduce: $(STAMP)
	@command -v dot >/dev/null || $(APT) graphviz >/dev/null 2>&1 || \
		echo "note: Graphviz 'dot' not available: diagrams are written as DOT only"
	$(BIN)/maglev-drake reproduce --out $(OUT)

test: $(STAMP)
	@command -v chromium >/dev/null || $(APT) chromium >/dev/null 2>&1 || \
		echo "note: Chromium not available: the browser check of the animation page is skipped"
	$(BIN)/python -m pytest -n $(JOBS) -q

# The documentation: Sphinx with the `docs` extra, offline, warnings as errors. A clean build
# every time: the gallery's examples and the Validation page are computed anew.
$(DOCSTAMP): pyproject.toml $(STAMP)
	$(BIN)/pip install -q -e '.[test,docs]'
	touch $(DOCSTAMP)

docs: $(DOCSTAMP)
	rm -rf docs/_build docs/_generated docs/auto_examples docs/generated docs/sg_execution_times.rst
	MPLBACKEND=Agg TQDM_DISABLE=1 $(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

# The built site in headless Chromium: screenshots not blank, no console error
docs-check: $(DOCSTAMP)
	@command -v chromium >/dev/null || $(APT) chromium >/dev/null 2>&1 || \
		{ echo "docs-check: Chromium not available"; exit 1; }
	$(BIN)/python docs/_scripts/browser_check.py docs/_build/html

bench: $(STAMP)
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .cache docs/_build docs/_generated docs/auto_examples docs/generated
