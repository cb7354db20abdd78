# Two commands on a fresh Debian 12 machine: `make run` and `make test`.
# Each first makes sure of a Dr.Jit-compatible LLVM (>= 19) and the .venv.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
OUT     ?= out/default

.PHONY: run test test-slow bench setup llvm clean

setup: llvm $(STAMP)

llvm:
	@$(PY) scenes/llvm.py --ensure

$(STAMP): pyproject.toml
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test]'
	@touch $(STAMP)

run: setup
	$(VPY) -m harness run --suite default --out $(OUT) --jobs 2

test: setup
	$(VPY) -m pytest -q
	$(VPY) -m harness check --suite ci --jobs 2 --no-progress

test-slow: setup
	$(VPY) -m pytest -q -m slow

bench: setup
	@ls benchmarks/bench_*.py >/dev/null 2>&1 || { echo 'no benchmarks yet'; exit 2; }
	for b in benchmarks/bench_*.py; do $(VPY) $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache
