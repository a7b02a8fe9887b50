SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: help demo test lint bench samples golden clean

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

lint: $(STAMP) ## ruff (style, and the core's banned imports) and mypy on the core
	$(BIN)/pip install --quiet -e '.[dev]'
	$(BIN)/ruff check polymorph_cli tests bench samples
	$(BIN)/mypy polymorph_cli/core --ignore-missing-imports

bench: $(STAMP) ## run the benchmarks (numbers, not assertions)
	$(BIN)/python bench/speed.py
	$(BIN)/python bench/quality.py --flubber
	$(BIN)/python bench/cache.py
	$(BIN)/python bench/scale.py
	$(BIN)/python bench/startup.py
	$(BIN)/python bench/rings.py
	$(BIN)/python bench/fuzz.py --examples 1000
	$(BIN)/python bench/icons.py --set both --pairs 300 --jobs 2  # needs npm for the icon sets

# Every sample in every format; each file depends on its input, so reruns redo only what
# changed and make -j is safe (outputs are written atomically, the cache is shared safely).
SAMPLE_CASES := $(wildcard samples/*.json)
SAMPLE_NAMES := $(notdir $(SAMPLE_CASES:.json=))
OUT := build/samples
POLYMORPH := $(BIN)/polymorph morph -q
SAMPLE_FILES := $(foreach n,$(SAMPLE_NAMES),$(addprefix $(OUT)/$(n)/,frames.json frames/.done anim.svg anim.gif anim.png anim.webp sheet.svg))

samples: $(SAMPLE_FILES) ## render every sample in every format into build/samples/

$(OUT)/%/frames.json: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format json -o $@

$(OUT)/%/frames/.done: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format svg -o $(@D)
	touch $@

$(OUT)/%/anim.svg: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format smil --pingpong --ease in-out -o $@

$(OUT)/%/anim.gif: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format gif --pingpong --ease in-out --size 240 -o $@

$(OUT)/%/anim.png: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format apng --pingpong --ease in-out --size 240 -o $@

$(OUT)/%/anim.webp: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format webp --pingpong --ease in-out --size 240 -o $@

$(OUT)/%/sheet.svg: samples/%.json $(STAMP)
	@mkdir -p $(@D)
	$(POLYMORPH) $< --format sheet -o $@

golden: $(STAMP) ## rewrite the golden files in tests/golden from the current output
	$(BIN)/python -m pytest tests/test_outputs.py --update-golden

clean: ## remove the virtual environment and outputs
	rm -rf $(VENV) out build
