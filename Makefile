# Two commands on a fresh machine: `make reproduce` and `make test`.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
OUT     ?= out
JOBS    ?= 2
# Debian packages the outputs and the browser test use, installed when missing (a fresh machine
# may have no package lists yet: update them once and retry)
APT     = sh -c 'apt-get install -y -q "$$0" || { apt-get update -q && apt-get install -y -q "$$0"; }'

.PHONY: reproduce test test-fast bench env clean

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
	$(BIN)/python -m pytest -n $(JOBS) --dist worksteal -q

# the unit-level checks only (no test marked slow): the edit-test loop
test-fast: $(STAMP)
	$(BIN)/python -m pytest -n $(JOBS) --dist worksteal -q -m "not slow"

bench: $(STAMP)
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .cache
