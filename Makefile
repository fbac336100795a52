# Two commands do everything on a fresh machine:
#   make demo   creates .venv (pinned, requirements.txt) if missing and renders the demo picture
#   make test   creates .venv if missing and runs the whole test suite
# Other targets: package, rig, fit, validate, bench.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BPY_SITE = $(VENV)/lib/python3.11/site-packages/bpy/5.0/python/lib/python3.11/site-packages
BLENDER_EXT = $(VENV)/lib/python3.11/site-packages/bpy/5.0/scripts/addons_core/bl_pkg/cli/blender_ext.py

.PHONY: venv test demo package rig rig-quick fit validate bench clean-venv

venv: $(VENV)/.installed

# The .pth file puts the OpenImageIO binding that ships inside the bpy wheel on the
# path of the plain interpreter too, so EXR files read the same with or without bpy.
$(VENV)/.installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	echo "$(abspath $(BPY_SITE))" > $(VENV)/lib/python3.11/site-packages/blender_bundled.pth
	touch $@

test: venv
	$(PY) -m pytest -q tests

# The capture rig (Mitsuba light tracing): all 27 configurations into captures/ (finished ones are
# skipped; about 25 min on 2 cores), or one low-resolution configuration into a temporary folder.
rig: venv
	nice -n 10 $(PY) -m caustic_cones rig

rig-quick: venv
	$(PY) -m caustic_cones rig --quick

clean-venv:
	rm -rf $(VENV)
