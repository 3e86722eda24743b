# Two commands on a fresh machine: `make reproduce` and `make test`.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
OUT     ?= out
JOBS    ?= 2

.PHONY: reproduce test bench env clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

env: $(STAMP)

reproduce: $(STAMP)
	@command -v dot >/dev/null || apt-get install -y -q graphviz >/dev/null 2>&1 || \
		echo "note: Graphviz 'dot' not available: diagrams are written as DOT only"
	$(BIN)/maglev-drake reproduce --out $(OUT)

test: $(STAMP)
	@command -v chromium >/dev/null || apt-get install -y -q chromium >/dev/null 2>&1 || \
		echo "note: Chromium not available: the browser check of the animation page is skipped"
	$(BIN)/python -m pytest -n $(JOBS) -q

bench: $(STAMP)
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .cache
