# babt: `make run` serves the API with two workers on a local SQLite file; `make test` runs lint,
# types and the whole test suite. Both create .venv and install the project into it first.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PORT ?= 8000
DATABASE_URL ?= sqlite:///./babt.db
export DATABASE_URL

.PHONY: install run test test-fast lint format bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

install: $(VENV)/.installed

run: install
	@if $(BIN)/babt keys check --file .babt_key --tenant local >/dev/null 2>&1; then \
		echo "API key in .babt_key is still valid: reusing it"; \
	else \
		$(BIN)/babt keys create --tenant local | tee /dev/stderr | awk '{print $$NF}' > .babt_key; \
	fi
	@echo "API key saved in .babt_key; serving on http://127.0.0.1:$(PORT) (Ctrl-C stops)"
	$(BIN)/babt serve --host 127.0.0.1 --port $(PORT) --workers 2

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

format: install
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

test: lint
	$(BIN)/pytest

# the fast loop while working: everything but the tests marked slow (a few minutes)
test-fast: install
	$(BIN)/pytest -m "not slow"

bench: install
	$(BIN)/python benchmarks/bench_service.py

clean:
	rm -rf $(VENV) babt.db babt.db-wal babt.db-shm .babt_key
