# Every target creates .venv and installs into it when needed, so `make demo` and `make test`
# each work as the very first command on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean venv schema report

# setuptools' note on editable installs (a UserWarning) is not for users; errors still print
$(STAMP): pyproject.toml
	@echo "installing horseleg and its dependencies into $(VENV) (once; about a minute)" >&2
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --upgrade pip
	@PYTHONWARNINGS=ignore::UserWarning $(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)
	@echo "installed: $(BIN)/horseleg" >&2

venv: $(STAMP)

# The paper's L3 sweep of both shipped horse models, each followed by its gait summary:
# horse_leg (Table 2 within 5 degrees, not leg-shaped) and horse_leg_gait (leg-shaped, walks like a
# leg); docs/reproduction.md compares them. The sweep's own table goes to /dev/null (summary prints it).
DEMO_MODELS := horse_leg horse_leg_gait

demo: $(STAMP)
	@mkdir -p demo-output
	@for m in $(DEMO_MODELS); do \
		echo "== $$m: horseleg sweep mechanisms/$$m.yaml --l3 min,avg,max" >&2; \
		$(BIN)/horseleg sweep mechanisms/$$m.yaml --l3 min,avg,max --jobs 2 \
			-o demo-output/$${m}_sweep.h5 --force >/dev/null || exit $$?; \
		$(BIN)/horseleg summary demo-output/$${m}_sweep.h5 || exit $$?; \
	done

# over every core (pytest-xdist); a line per test file as it finishes, the ten slowest tests at the end.
# worksteal: a worker that runs out of tests takes queued ones from the other, so no long test queued
# behind others keeps a core idle at the end of the run (what --dist load and loadfile can do).
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist worksteal

lint: $(STAMP)
	$(BIN)/ruff check horseleg_cli tests tools benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) demo-output .pytest_cache

schema: $(STAMP)
	$(BIN)/horseleg schema > horseleg.schema.json

report: $(STAMP)
	$(BIN)/python tools/make_reproduction_report.py

.PHONY: figures
figures: $(STAMP)
	$(BIN)/python tools/make_figures.py
