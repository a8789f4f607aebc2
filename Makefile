# The two set-up commands of the README. Both create (or update) the same virtual environment first.
#   make demo   install, show the shipped (trained) default controller walking, then train a short fresh run of
#               the default decentral controller on the embedded default connectome
#   make test   install, then run the test suite (tests/test_docs.py builds the docs site with mkdocs --strict)
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
DEMO_RUN := runs/demo-$(shell date +%Y%m%d-%H%M%S)
DEMO_ITERATIONS ?= 60

.PHONY: demo test test-fast install clean-venv

install: $(VENV)/.installed

# torch is pinned here so that pip takes the local CPU build instead of a multi-GB CUDA one. On a machine without
# that local wheel, PyPI's torch==2.13.0 is the CUDA build; TORCH_INDEX names an index to take torch from instead,
# e.g. `make test TORCH_INDEX=https://download.pytorch.org/whl/cpu` (the CPU build). Empty (the default): pip's
# own index and configuration, as before. The later `pip install -e` finds torch installed and keeps it.
TORCH_INDEX ?=
TORCH_INDEX_ARGS := $(if $(strip $(TORCH_INDEX)),--index-url $(TORCH_INDEX))

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0 $(TORCH_INDEX_ARGS)
	$(BIN)/python -m pip install --quiet -e '.[dev,ray,docs]'
	touch $@

demo: install
	$(BIN)/decentral --help
	@echo "== 1. the shipped default controller (trained by the project, see decentral/pretrained/default/PROVENANCE.md)"
	$(BIN)/decentral evaluate --pretrained default --episodes 2 --video --out runs/pretrained-default/eval
	@echo "== 2. the embedded synthetic connectome it is wired from"
	$(BIN)/decentral connectome summary --synthetic
	@echo "== 3. a short fresh training run ($(DEMO_ITERATIONS) iterations): far too short to walk; a fresh run needs ~1M env steps"
	$(BIN)/decentral train --config configs/default.yaml --run-dir $(DEMO_RUN) --set run.iterations=$(DEMO_ITERATIONS)
	$(BIN)/decentral evaluate $(DEMO_RUN) --episodes 3
	@echo "== the shipped controller walking: runs/pretrained-default/eval/episode.gif, its gait (footfall diagram and hip-hip phase): runs/pretrained-default/eval/gait_diagram.png, hip_phase.png; the short run: $(DEMO_RUN)/eval/"

# Two pytest-xdist workers, one per core; loadgroup keeps an xdist_group on one worker and, without the reorder,
# hands tests out in collection order (tests/conftest.py collects the slowest first).
TEST_WORKERS ?= 2
XDIST := -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder

test: install
	$(BIN)/python -m pytest -q $(XDIST) --durations=15

# The edit-test loop: everything but end-to-end runs (tests/e2e/, and the tests elsewhere that use a training
# fixture), Ray and the slow learning checks (about a minute).
test-fast: install
	$(BIN)/python -m pytest -q $(XDIST) --ignore=tests/e2e -m "not e2e and not slow and not ray"

clean-venv:
	rm -rf $(VENV)
