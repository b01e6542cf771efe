# All set-up on a fresh machine: `make demo` or `make test` create .venv when missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
KERNELS := $(wildcard model/compiled/*.pyx model/compiled/*.pxi)

.PHONY: demo test test-fast figures bench fmus clean kernels

# the install builds the compiled kernels (model/compiled/*.pyx, Cython + gcc) in place
$(STAMP): pyproject.toml setup.py $(KERNELS)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

# rebuild only the compiled kernels after editing a .pyx (seconds; the install does it too)
kernels: $(STAMP)
	$(PY) setup.py -q build_ext --inplace

fmus: $(STAMP)
	mkdir -p build
	for s in model/scenes/*.toml; do $(PY) -m fmu_build $$s -o build/$$(basename $$s .toml).fmu || exit 1; done

# the paper's Figs 5, 7, 9 and the speed-error plot into build/demo (about a minute after set-up);
# the FMU is rebuilt each time (a few seconds), so it follows the model's sources
demo: $(STAMP)
	mkdir -p build
	$(PY) -m fmu_build model/scenes/cascapedia.toml -o build/cascapedia.fmu
	$(PY) examples/demo.py --build build --out build/demo

# every committed figure, regenerated (about 5 min on 2 shared cores, most of it the 100 s wave run)
figures: $(STAMP)
	$(PY) examples/cascapedia.py --out docs/figures/cascapedia --csv build/figures/cascapedia_wave.csv
	$(PY) examples/net.py --out docs/figures/net
	$(PY) examples/vessel/build.py
	$(PY) examples/vessel/run_vessel_fmpy.py examples/vessel/build --png examples/vessel/vessel_coupled.png
	$(VENV)/bin/aquamoor run cascapedia --set current.speed=0 --set wave.theory=stokes2 --set wave.height=3 \
	    --set wave.period=8.5 --set wave.direction=67.5 --set wave.ramp_time=8.5 \
	    --duration 20 --step 0.5 --fps 5 --animate docs/figures/cascapedia/cascapedia_waves.gif
	-git status --short docs/figures examples/vessel/vessel_coupled.png   # what changed

# one line of progress per test file, the 15 slowest tests at the end; Ctrl-C stops the run
test: $(STAMP)
	$(PY) -m pytest -ra --durations=15

# everything not marked slow (each slow test takes over ~5 s)
test-fast: $(STAMP)
	$(PY) -m pytest -ra --durations=15 -m "not slow"

bench: $(STAMP)
	$(PY) -m pip install -q -e '.[bench]'
	$(PY) benchmarks/run_all.py
	$(PY) benchmarks/targets.py
	$(PY) benchmarks/scaling.py
	$(PY) benchmarks/jacobian_cost.py
	$(PY) benchmarks/fmu_overhead.py
	$(PY) benchmarks/newton_settings.py
	$(PY) benchmarks/stage_loop.py
	$(PY) benchmarks/kernel_f.py
	$(PY) benchmarks/moordyn_compare.py

clean:
	rm -rf build $(VENV) .pytest_cache model/compiled/*.c model/compiled/*.so
