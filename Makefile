# dftc: the two quickstart commands are `make reproduce` and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: reproduce test docs configurations evaluation robustness campaign tuning tuning-rank bench bench-fresh clean fuzz mutants site schema

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# reinstall whenever pyproject.toml changes (the stamp is older than it)
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

reproduce: $(VENV)/.installed
	$(BIN)/dftc precompile --if-missing
	$(BIN)/dftc reproduce --out $(OUT)

test: $(VENV)/.installed-test
	$(BIN)/dftc precompile --if-missing
	$(BIN)/python -m pytest -n 2 --dist loadfile

# the property-based fuzz tests (tests/test_fuzz_*.py) with thousands of random examples each;
# failures are kept in .hypothesis/ and replayed first next time (make test runs few, derandomized)
fuzz: $(VENV)/.installed-test
	DFTC_HYPOTHESIS_PROFILE=fuzz $(BIN)/python -m pytest tests/test_fuzz_scenario.py tests/test_fuzz_expr.py \
		tests/test_fuzz_urdf.py tests/test_fuzz_cli.py tests/test_fuzz_campaign.py

# each documented single-line mutant of src/ (tools/mutants.toml) against the tests named for it:
# every one must be killed (about 10 min; the engine mutants recompile their own numba cache)
mutants: $(VENV)/.installed-test
	$(BIN)/python tools/mutants.py

# regenerate docs/REPRODUCTION.md and docs/figures/ from the current code
docs: $(VENV)/.installed
	$(BIN)/dftc reproduce --out $(OUT) --docs docs

# the paper's parameters on every shipped arm -> docs/CONFIGURATIONS.md
configurations: $(VENV)/.installed
	$(BIN)/dftc configurations --out $(OUT)/configurations --docs docs

# every controller, gain regime and observer level on the paper's and library faults -> docs/EVALUATION.md
evaluation: $(VENV)/.installed
	$(BIN)/dftc evaluate --out $(OUT)/evaluation --docs docs

# every observer level and controller under the realistic preset, over many seeds, with the study gains and
# the shipped tuned ones (src/dftc/tuned/) -> docs/ROBUSTNESS.md
robustness: $(VENV)/.installed
	$(BIN)/dftc robustness --out $(OUT)/robustness --docs docs

# the shipped fault campaign (both paper arms, every fault kind x magnitude x joint x controller x
# observer level, the study gains, 10 seeds; docs/campaigns/tuned_paper.toml adds the tuned ones) on a local Dask cluster -> docs/CAMPAIGNS.md
campaign: $(VENV)/.installed
	$(BIN)/dftc campaign campaign_paper --out $(OUT)/campaign --docs docs

# the API reference, built from the docstrings (numpydoc) with every warning an error -> $(OUT)/site
$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@ $(VENV)/.installed

site: $(VENV)/.installed-docs
	$(BIN)/python -m sphinx -W --keep-going -q -b html docs/site $(OUT)/site
	@echo "site: $(OUT)/site/index.html"

# every controller with every observer level tuned on A and B (dftc tune), judged on held-out seeds
# -> docs/TUNING.md and src/dftc/tuned/, which robustness and campaign take (resumable: rerun after an interruption)
tuning: $(VENV)/.installed
	$(BIN)/dftc tuning --out $(OUT)/tuning --docs docs

# do the tunes' 3 s runs rank trials as 20 s runs do? -> docs/TUNING_RANK.md (about 10 min on 2 cores)
tuning-rank: $(VENV)/.installed
	$(BIN)/dftc tuning --rank --out $(OUT)/tuning_rank --docs docs

# the JSON Schema of scenario files -> docs/scenario.schema.json
schema: $(VENV)/.installed
	$(BIN)/dftc schema --out docs/scenario.schema.json

clean:
	rm -rf $(OUT) .pytest_cache

# benchmarks (references: numpy, solve_ivp, python-control, MuJoCo) -> benchmarks/results.json, RESULTS.md
bench: $(VENV)/.installed-test
	$(BIN)/python benchmarks/bench_engine.py

# the quickstart's make reproduce on a fresh clone of HEAD (a new .venv, an empty cache), timed by phase
# -> benchmarks/fresh_reproduce.json (minutes: it installs every dependency again)
bench-fresh: $(VENV)/.installed
	$(BIN)/python benchmarks/fresh_reproduce.py
