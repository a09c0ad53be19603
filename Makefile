# The two commands of the README: `make demo` (main job on the default venue) and `make test`.
# Both do all set-up on a fresh machine first (scripts/setup.sh).
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out/demo

.PHONY: setup demo test test-all bench bench-quick lock

setup:
	@bash scripts/setup.sh

demo: setup
	$(VENV)/bin/vstk demo -o $(OUT)

test: setup
	$(PY) -m pytest -n 2 --dist loadfile -q

test-all: setup
	$(PY) -m pytest -n 2 --dist loadfile -q -m ""

bench: setup
	$(VENV)/bin/vstk bench

bench-quick: setup
	$(VENV)/bin/vstk bench --quick

lock:
	{ echo '# Fully pinned environment for vstk (pip freeze). Regenerate with: make lock'; \
	  $(PY) -m pip freeze --all --exclude-editable | grep -v -E '^(vstk|pip)=='; } > requirements.lock
