# The two commands of the README.  Each creates .venv on first use (fresh machine) and
# reinstalls when pyproject.toml or constraints.txt change.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# Index that serves torch's CPU build.  Empty (default): whatever pip's configuration provides
# (on the project machines a local wheel directory holds the CPU wheel).  On an ordinary machine
# with only PyPI, PyPI's torch==2.13.0 is the multi-GB CUDA build: run
#     make test TORCH_INDEX=https://download.pytorch.org/whl/cpu
TORCH_INDEX ?=

.PHONY: report test bench mutation docs thesis clean-venv

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# CPU build of torch first, pinned (a bare 'torch' would pull a multi-GB CUDA build)
	$(BIN)/pip install --quiet torch==2.13.0 $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(BIN)/pip install --quiet -c constraints.txt -e ".[nn,test,cluster]"
	# write the ~1 GB just installed to disk now: its background write-back otherwise slows the
	# first test run by ~10 s (measured on the 2-core project machine)
	sync
	touch $@

report: $(VENV)/.installed   ## main job: model verification + quick Chapter 2 NNMPC study (2-5 min)
	$(BIN)/symctl report
	$(BIN)/python studies/chapter2_nnmpc.py --preset quick --out results/chapter2_quick

# every thesis study at its full preset: the spec files (studies/specs/) and the MICO script, resumable
# (a re-run reuses every finished record); SCHEDULER=local|tcp://host:8786 runs them on Dask
WORKERS ?= 2
SCHEDULER ?= none
THESIS_OUT ?= results/thesis
thesis: $(VENV)/.installed   ## the whole thesis, full presets (measured wall time in the README)
	$(BIN)/symctl study run studies/specs/*.toml --out $(THESIS_OUT) --workers $(WORKERS) --scheduler $(SCHEDULER)
	$(BIN)/python studies/mico_adrc_pp.py --preset full --out $(THESIS_OUT)/mico_adrc_pp --workers $(WORKERS) \
		--scheduler $(SCHEDULER)

# PYTEST_DISABLE_PLUGIN_AUTOLOAD + explicit -p: pytest marks every module of an auto-loaded plugin's
# distribution for assertion rewriting, i.e. all of hypothesis (80 modules, ~1 s per xdist worker);
# loaded by name, only the plugin module itself is rewritten.  Plain `pytest` works too, slower.
test: $(VENV)/.installed     ## the test-suite (what CI runs)
	PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 $(BIN)/python -m pytest -p xdist.plugin -p _hypothesis_pytestplugin \
		-n 2 --dist loadgroup

# mutation testing of the numerical core (not in CI: tens of minutes; docs/testing.md).
# MUTATE: the shards to run (default: all of tools/mutation.py's packages)
MUTATE ?=
mutation: $(VENV)/.installed
	$(BIN)/pip install --quiet "mutmut==3.8.1"
	rm -rf mutants
	$(BIN)/python tools/mutation.py $(MUTATE)

# the documentation site into site/: --strict makes a broken link, a page missing from the nav or a
# docstring mkdocstrings cannot render an error (mkdocs.yml; CI runs it after the tests)
$(VENV)/.docs-installed: $(VENV)/.installed
	$(BIN)/pip install --quiet -c constraints.txt -e ".[nn,test,cluster,docs]"
	touch $@

docs: $(VENV)/.docs-installed   ## the documentation site (site/index.html)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

bench: $(VENV)/.installed
	$(BIN)/symctl bench dynamics --markdown

clean-venv:
	rm -rf $(VENV)
