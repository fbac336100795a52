# Two commands do everything on a fresh machine:
#   make demo   creates .venv (pinned, requirements.txt) if missing and renders the demo picture
#   make test   creates .venv if missing and runs the whole test suite
# Other targets: check (the fast subset of the tests), package, rig, fit, validate, bench.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BLENDER_EXT = $(VENV)/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py

.PHONY: venv test check demo package ies-check rig rig-quick references departed fit fill-grid fill-grid-check fit-departed validate validate-far-field fixtures bench bench-sweep vessels plane-references near-field caustics pictures clean-venv

venv: $(VENV)/.installed

# Every package is a pinned wheel from requirements.txt (OpenImageIO too: nothing is
# borrowed from inside the bpy wheel).
$(VENV)/.installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

test: venv
	$(PY) -m pytest -q tests

# The fast subset (< 3 min): every test not marked slow (renders, light tracing, fits).
check: venv
	$(PY) -m pytest -q -m "not slow" tests

# The demo: the maqsura of the Córdoba hall with its jar lamps and a polycandelon (67 Caustic
# Cones, baked so the file renders without the add-on), one Cycles frame -> renders/demo_0001.png.
demo: venv
	$(PY) -m caustic_cones mosque --section maqsura --jar-lamps --polycandela --bake --out renders/demo.blend
	$(PY) scenes/render.py renders/demo.blend --engine cycles --samples 32 --resolution 640x360 --out renders/ --prefix demo

# The extension zip. Blender wants the manifest beside the package's __init__.py, so the
# package's files and the top-level manifest are staged together, then built and validated
# with Blender's own tool (it ships inside the bpy wheel). What the zip leaves out (the CLI,
# rig, fit, evaluate, benches) is the manifest's [build] paths_exclude_pattern.
PACKAGE_STAGE := dist/stage/caustic_cones
package: venv
	rm -rf dist/stage && mkdir -p $(PACKAGE_STAGE)
	cp -R caustic_cones/. $(PACKAGE_STAGE)/
	cp blender_manifest.toml $(PACKAGE_STAGE)/
	$(PY) $(BLENDER_EXT) build --source-dir $(PACKAGE_STAGE) --output-dir dist
	$(PY) $(BLENDER_EXT) validate dist/caustic_cones-$$($(PY) -c "import tomllib; print(tomllib.load(open('blender_manifest.toml', 'rb'))['version'])").zip
	rm -rf dist/stage

# The capture rig (Mitsuba light tracing): all 27 configurations into captures/ (finished ones are
# skipped; about 25 min on 2 cores), or one low-resolution configuration into a temporary folder.
rig: venv
	nice -n 10 $(PY) -m caustic_cones rig

rig-quick: venv
	$(PY) -m caustic_cones rig --quick

# Photographs -> fitted profiles (captures/fits, JSON + IES) and the add-on's built-ins
# (caustic_cones/data/profiles/<fixture>-<fill>.json, which lamp placement predicts from); then the fill grid
# (below); then each
# departed lamp fitted with the NOMINAL description (captures/departed/<lamp>/fits); then
# `make validate` writes the validation report (reports/validation).
DEPARTED_LAMPS = $(notdir $(patsubst %/,%,$(dir $(wildcard captures/departed/*/departures.toml))))
# (the departed lamps' ray optics are the nominal ones: captures/.cache/priors keeps them between runs)
PRIOR_CACHE := captures/.cache/priors
fit: venv
	nice -n 10 $(PY) -m caustic_cones fit --export-builtins --prior-cache $(PRIOR_CACHE)
	$(MAKE) fill-grid
	$(MAKE) fit-departed

# The shipped fixtures' ray optics traced on a grid of fills (caustic_cones/data/ray_optics_fills.npz), from which
# a prediction at an uncaptured fill is interpolated (about 12 CPU min); depends on the description and the tracer
# only, so it is regenerated without refitting. `fill-grid-check` measures the interpolation against direct
# traces at mid-grid fills (reports/validation/fill_grid.md).
fill-grid: venv
	nice -n 10 $(PY) -m caustic_cones.fit.fill_grid_export --prior-cache $(PRIOR_CACHE)

fill-grid-check: venv
	nice -n 10 $(PY) -m caustic_cones.evaluate.validate.fill_grid_check --prior-cache $(PRIOR_CACHE)

fit-departed: venv
	for lamp in $(DEPARTED_LAMPS); do \
	  described=$$(sed -n 's/^described_by = "\(.*\)"$$/\1/p' captures/departed/$$lamp/departures.toml); \
	  nice -n 10 $(PY) -m caustic_cones fit --captures captures/departed/$$lamp/captures \
	    --apparatus $${described:-captures/apparatus.toml} --out captures/departed/$$lamp/fits \
	    --prior-cache $(PRIOR_CACHE) || exit 1; \
	done

# Six departed lamps (caustic_cones/rig/departed.py: the nominal description with several numbers
# changed at once, fixed seed) and five outside the description's family (caustic_cones/rig/drawn_departures.py:
# vessels redrawn as no setting of its numbers draws them), each at one fill, photographed at the three heights,
# with references at 1 m and 2.5 m -> captures/departed/ (finished parts are skipped).
departed: venv
	nice -n 10 $(PY) -m caustic_cones.rig.departed
	nice -n 10 $(PY) -m caustic_cones.rig.drawn_departures

validate: venv
	nice -n 10 $(PY) -m caustic_cones validate

# Far-field ground truth (1 m and 3 m, fills 0.9 and 0.7; Mitsuba, ~4 min) into captures/references,
# and the validation report's far-field section alone (seconds).
references: venv
	nice -n 10 $(PY) -m caustic_cones.rig.references

validate-far-field: venv
	$(PY) -m caustic_cones validate --far-field-only

# The seed paper's comparison, fixture x fill x height, from the fitted cones (reports/fixtures; ~20 s).
fixtures: venv
	$(PY) -m caustic_cones.evaluate.fixtures

# Speed against error of every method (reports/bench: CSV, Markdown table, plots, machine);
# about 30 min on 2 cores; then the light's render cost against a plain point light at equal samples
# (reports/bench/light_cost.md, ~6 min). `bench --quick` (< 2 min) runs inside `make test`.
bench: venv
	nice -n 10 $(PY) -m caustic_cones bench
	nice -n 10 $(PY) -m caustic_cones.blender.bench.light --report reports/bench/light_cost.md --res 256 --samples 64 --repeat 9

# Flicker: analysis of every captures/*/flame.mp4 against its truth.toml (table), and the
# Build Flicker scale benchmark (1000 lamps x 1000 frames; time, memory, .blend size).
flicker-table: venv
	$(PY) -m caustic_cones.flicker.truth_table

# A study on Dask: 8 set-ups one by one against the sweep's workers; speed-up, overhead per set-up, memory
# per worker, 180 set-ups on 1/10/50 workers on paper (reports/bench/sweep.md, ~15 min on 2 cores).
bench-sweep: venv
	nice -n 10 $(PY) -m caustic_cones.blender.bench.sweep --report reports/bench/sweep.md

flicker-bench: venv
	nice -n 10 $(PY) -m caustic_cones.blender.bench.flicker --lamps 1000 --frames 1000

# The Córdoba prayer hall with 240 jar lamps and 304 polycandelon cups, baked for add-on-free renders.
mosque: venv
	$(PY) -m caustic_cones mosque --out scenes/cordoba.blend --jar-lamps --polycandela --bake

# Caustic Cones read from the real IES files of tests/core/ies_corpus against Cycles' own IES
# Texture node on a floor: flux ratio and shape error per file (about 1 min).
ies-check: venv
	nice -n 10 $(PY) -m caustic_cones.blender.measure.ies_check tests/core/ies_corpus tests/core/ies_corpus/derived

# The committed pictures (README, reports/mosque): the full hall (544 Caustic Cones, visible lamps,
# baked) by night (Night View: exposure from the view's measured luminance, Ward 1994) and at its
# fixed +9 EV, and night close-ups of a jar lamp and of a polycandelon. Cycles CPU, 640x360, 32 spp
# (clean once denoised; 8 spp left blotches on the floor), denoised with OpenImageDenoise (the file's
# setting), 2 threads, niced. Render times: reports/mosque/README.md.
PICTURES_RENDER = nice -n 10 $(PY) scenes/render.py renders/pictures/hall.blend --engine cycles --resolution 640x360 --threads 2 --samples 32 --out reports/mosque/
# Can one see the caustic? The floor of a lateral bay under the jar lamps, its contrast and the flame at which the pool
# is just visible (reports/mosque/caustics.md); the hall's bounce light from its lux maps with and without bounces.
CAUSTICS_WORK := renders/caustics
caustics: venv
	nice -n 10 $(PY) -m caustic_cones mosque --out $(CAUSTICS_WORK)/hall.blend --jar-lamps --polycandela
	for bounces in 0 4; do nice -n 10 $(PY) -m caustic_cones lux-map $(CAUSTICS_WORK)/hall.blend --plane-height 0.01 \
	  --bounces $$bounces --samples 128 --pixel-size 0.25 --out $(CAUSTICS_WORK)/floor_bounces$$bounces || exit 1; done
	nice -n 10 $(PY) -m caustic_cones.evaluate.caustic_visibility --out reports/mosque/caustics.md \
	  --lux-maps $(CAUSTICS_WORK)/floor_bounces0_bays.csv $(CAUSTICS_WORK)/floor_bounces4_bays.csv

pictures: venv
	nice -n 10 $(PY) -m caustic_cones mosque --out renders/pictures/hall.blend --jar-lamps --polycandela --bake
	$(PICTURES_RENDER) --prefix hall_night --night-view
	$(PICTURES_RENDER) --prefix hall_fixed_ev
	$(PICTURES_RENDER) --prefix jar_lamp_close_up --camera "Jar lamp close-up camera" --night-view
	$(PICTURES_RENDER) --prefix polycandelon_close_up --camera "Polycandelon close-up camera" --night-view

clean-venv:
	rm -rf $(VENV)

# Vessels nobody photographed (reports/validation/vessels.md): the Mitsuba traces of the five drawn
# vessels (cached in captures/vessels/, ~20 s each), then the description's ray optics against them.
vessels: venv
	nice -n 10 $(PY) -m caustic_cones.evaluate.validate.vessels render
	nice -n 10 $(PY) -m caustic_cones.evaluate.validate.vessels report

# Near a lamp (reports/validation/near_field.md, issue 17): light-traced references on tilted floors, walls
# and a step (captures/references/planes, 37 surfaces at 25 s each, ~16 min; finished ones are skipped),
# then the crossing-cone model, the coaxial lights and today's single light against them, and what EEVEE's
# influence windows could carry of the near field (reports/validation/eevee_windows.md, ~90 s).
plane-references: venv
	nice -n 10 $(PY) -m caustic_cones.rig.plane_references

near-field: venv
	nice -n 10 $(PY) -m caustic_cones.evaluate.validate.near_field
	nice -n 10 $(PY) -m caustic_cones.evaluate.validate.eevee_windows
