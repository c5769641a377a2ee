# Two entry points (README quick start): `make report` and `make test`.
# Each creates/uses a local virtual environment in .venv with the project installed editable.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: report test prove bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,distributed]'
	touch $(STAMP)

report: $(STAMP)
	$(BIN)/fvsafc report

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/ruff check fvsafc proofs tests analysis
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

prove: $(STAMP)
	$(BIN)/fvsafc prove

bench: $(STAMP)
	$(BIN)/fvsafc bench

clean:
	rm -rf $(VENV) build *.egg-info
