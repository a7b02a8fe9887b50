SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: help demo test bench clean

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

demo: $(STAMP) ## install, then morph a bundled sample into out/demo/
	rm -rf out/demo
	$(BIN)/polymorph morph samples/star-to-cross.json --frames 21 --format svg -o out/demo
	$(BIN)/polymorph morph samples/star-to-cross.json --frames 21 --format json -o out/demo/frames.json
	@echo "demo frames written to out/demo/ (SVG per frame, frames.json)"

test: $(STAMP) ## install, then run the test suite
	$(BIN)/python -m pytest

bench: $(STAMP) ## run the benchmarks (numbers, not assertions)
	$(BIN)/python bench/speed.py
	$(BIN)/python bench/intersections.py

clean: ## remove the virtual environment and outputs
	rm -rf $(VENV) out build
