# Two commands do all set-up on a fresh Debian machine with Python 3.11:
#   make demo   - virtualenv in .venv, install, system check, run the demo archive
#   make test   - the same set-up, then the whole test suite (what CI runs)
#   make test-fast - the tests that need no Prefect server and no whole archive
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup demo test test-fast clean

$(BIN)/.installed: pyproject.toml tests/thirdparty_plugin/pyproject.toml
	@bash deploy/check-system.sh
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	$(BIN)/pip install -q -e tests/thirdparty_plugin
	@touch $@

setup: $(BIN)/.installed
	@bash deploy/check-system.sh

demo: setup
	$(BIN)/rockcat demo

test: setup
	@bash deploy/install-chromium.sh
	@$(BIN)/python -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

test-fast: setup  # the tests that start no server and process no whole archive (under a minute)
	@$(BIN)/python -m pytest -q -m "not slow and not server and not realdata"

clean:
	rm -rf $(VENV) demo .pytest_cache
