# Two commands on a fresh Debian 12 machine: `make run` and `make test`.
# Each first makes sure of a Dr.Jit-compatible LLVM (>= 19), Debian's chromium (the viewer's
# browser tests) and the .venv.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
OUT     ?= out/default

CHROMIUM := /usr/bin/chromium

.PHONY: run test test-slow bench setup llvm chromium clean

setup: llvm chromium $(STAMP)

llvm:
	@$(PY) scenes/llvm.py --ensure

# the browser for tests/test_viewer.py (Playwright drives it; its own browser download is not used):
# installed as root (CI); otherwise the command is printed and the browser tests skip, saying why
chromium:
	@if [ -x $(CHROMIUM) ]; then echo "chromium: $(CHROMIUM)"; \
	elif [ "$$(id -u)" = 0 ]; then echo "installing chromium ..." >&2; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null \
	  && echo "chromium: $(CHROMIUM)"; \
	else echo "warning: no $(CHROMIUM): the viewer's browser tests will skip; as root run:" \
	  "apt-get update && apt-get install -y chromium" >&2; fi

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

run: setup
	$(VPY) -m harness run --suite default --out $(OUT) --jobs 2

test: setup
	$(VPY) -m pytest -q -n 2
	$(VPY) -m harness check --suite ci --jobs 2 --no-progress

test-slow: setup
	$(VPY) -m pytest -q -m slow

bench: setup
	@ls benchmarks/bench_*.py >/dev/null 2>&1 || { echo 'no benchmarks yet'; exit 2; }
	for b in benchmarks/bench_*.py; do $(VPY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache
