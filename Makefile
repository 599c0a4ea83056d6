# Two commands do all set-up on a fresh machine with Python 3.11, 3.12 or 3.13 and make:
#   make demo   create .venv, install, run the shipped 120 kN/m scenario with the seed's PO/PC variants
#   make test   create .venv, install, lint, build the manual and run the test suite
# The first of these that runs (a pyenv shim of a version not activated exists but does not).
PYTHON ?= $(shell for p in python3.11 python3.12 python3.13 python3; do $$p -c '' 2>/dev/null && command -v $$p && break; done)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: install docs demo test test-slow attack reproduce readme physics-table screenshot lint format bench bench-methods bench-teleop bench-teleop-channels clean link-traces link-readme

# hapticsim's pinned packages are locked for Python 3.11-3.13 (one lock; CI tests 3.11 and
# 3.13): say so in one line rather than fail half-way through an install.
$(STAMP): pyproject.toml requirements.lock
	@$(PYTHON) -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' 2>/dev/null || { \
	  echo "make: hapticsim needs Python 3.11, 3.12 or 3.13; '$(PYTHON)' is $$($(PYTHON) --version 2>/dev/null || echo missing): install one or run make PYTHON=/path/to/python3.13"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	@echo "installing the locked packages into $(VENV) (a few hundred MB on a fresh machine)"
	$(BIN)/python -m pip install --progress-bar on -c requirements.lock -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/hapticsim run scenarios/excalibur_wall_120k.yaml --po none,old,sampled,predictive --out out

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet
	$(BIN)/python -m pytest -m "not slow" -n 2 -q

# The slow studies (the paper's reproduction, the benchmark's quick run, the real-time link, the
# browser): CI runs them after make test; one process, so the link's timing has a core to itself.
test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow -q

# The manual, into build/site/ (strict: a broken link or reference fails).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# The attack suite (docs/reliability.md): hapticsim used as an adversary would, each class of
# failure a bounded test (under a minute); `make test` (CI) runs it too.
attack: $(STAMP)
	$(BIN)/python -m pytest -q tests/test_attack.py

reproduce: $(STAMP)
	$(BIN)/hapticsim reproduce --out out/reproduce

# The README's generated blocks (model card, the reproduction's captions and tables); a test
# fails when they and the runs disagree. The figures the README shows come from the same runs.
readme: $(STAMP)
	$(BIN)/python -m hapticsim.studies.readme
	$(BIN)/hapticsim reproduce --out out/reproduce --quiet
	cp out/reproduce/fig5.png out/reproduce/fig6.png out/reproduce/fig7.png out/reproduce/fig8.png out/reproduce/section4.png out/reproduce/resolution.png docs/figures/

# The accuracy-cost table the physics defaults were chosen from (minutes; README block).
physics-table: $(STAMP)
	$(BIN)/python benchmarks/physics_table.py --write

# The README's picture: the 120 kN/m comparison at t = 0.3 s (the viewer opens at the end of a
# recording, so the recording ends at the chosen frame), rendered headless in Debian's chromium.
SHOT_TIME ?= 0.3
screenshot: $(STAMP)
	$(BIN)/hapticsim compare scenarios/excalibur_wall_120k.yaml --set duration=$(SHOT_TIME) --rrd out/screenshot.rrd --quiet
	$(BIN)/python -c "from hapticsim.views.webview import screenshot; print(screenshot('out/screenshot.rrd', 'docs/figures/compare.png'))"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# The methods' Z-width benchmark (docs/zwidth.md; its time, quick and full, printed at the end):
# its per-condition results and figure are shipped in docs/, the README's blocks are made from them.
bench-methods: $(STAMP)
	$(BIN)/hapticsim bench-methods --quick --out out/bench_methods_quick --no-rrd --quiet --force
	$(BIN)/hapticsim bench-methods --out out/bench_methods
	$(BIN)/python -c "import json; q, f = (json.load(open(f'out/{d}/bench.json')) for d in ('bench_methods_quick', 'bench_methods')); print(f\"bench-methods: quick {q['seconds']:.0f} s, full {f['seconds']:.0f} s {f['seconds_by_part']}\")"
	mkdir -p docs/bench
	cp out/bench_methods/conditions.csv docs/bench/conditions.csv
	cp out/bench_methods/boundaries.png docs/figures/bench_boundaries.png
	$(BIN)/python -m hapticsim.studies.readme --bench-only

# The teleoperation benchmark (~15 min of 2 cores): runs (or resumes) the full grid in
# out/bench_teleop, then ships its rows, figure and summary block.
bench-teleop: $(STAMP)
	$(BIN)/hapticsim bench-teleop --out out --quiet
	$(BIN)/python -m hapticsim.studies.bench_teleop --write bench-teleop --from out/bench_teleop

# The channel's other impairments (bursty loss, jitter, varying delay; ~3 min):
# docs/teleoperation.md's block bench-teleop-channels.
bench-teleop-channels: $(STAMP)
	$(BIN)/hapticsim bench-teleop --channels --out out --quiet
	$(BIN)/python -m hapticsim.studies.bench_teleop --write bench-teleop-channels --from out/bench_teleop_channels

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py --write

# The device link: the shipped timing traces (each a live serve + control run on this machine,
# ~15 s; README block link-timing) and how each shifts the wall's stable stiffness (~4 min;
# block link-stiffness).
link-traces: $(STAMP)
	$(BIN)/python -m hapticsim.link.measure idle
	$(BIN)/python -m hapticsim.link.measure loaded --load 2
	$(BIN)/python -m hapticsim.link.measure loaded-no-rt --load 2 --no-realtime

link-readme: $(STAMP)
	$(BIN)/python -m hapticsim.link.stiffness --write

clean:
	rm -rf $(VENV) out build dist .pytest_cache .ruff_cache .hypothesis
