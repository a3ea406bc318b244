# Two commands: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= results
# Constraints: the exact versions the suite last passed with. `make LOCK= test` installs
# unpinned (newest releases pip resolves); `make lock` rewrites the file from .venv.
LOCK ?= requirements.lock
CONSTRAINTS := $(if $(LOCK),-c $(LOCK),)

.PHONY: demo test lint format bench clean lock

$(STAMP): pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip $(CONSTRAINTS)
	$(BIN)/python -m pip install --quiet -e '.[test]' $(CONSTRAINTS)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/drake-push reproduce --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

test: lint
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_optimizer.py

lock: $(STAMP)
	{ sed -n '1,3p' requirements.lock; \
	  $(BIN)/python -m pip freeze --all --exclude-editable | grep -v -e '^setuptools==' -e '^drake_push'; \
	} > requirements.lock.new && mv requirements.lock.new requirements.lock

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
