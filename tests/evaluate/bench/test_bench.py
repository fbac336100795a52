"""The bench: its error law and headline arithmetic, the brute-force calibration, and `bench --quick`'s outputs.

`bench --quick` is checked for the shape of what it writes (columns, one row per
method and sweep point, finite times, plots present), not for its numbers: the
numbers are the full bench's (reports/bench/), measured on a shared machine.
"""
import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from caustic_cones.evaluate import ROOT
from caustic_cones.evaluate.bench import anyfill as bench_anyfill
from caustic_cones.evaluate.bench import run as bench

pytestmark = pytest.mark.slow    # (renders, light tracing or fits: `make check` leaves it out)

TRUTH = os.path.join(ROOT, "captures", bench.DEFAULT_CONFIG, "floor.exr")


def test_error_law_recovers_a_and_b():
    a, b = 4.0, 0.05 ** 2
    t = np.array([1.0, 4.0, 16.0, 64.0])
    fitted_a, fitted_b = bench.fit_error_law(t, np.sqrt(a / t + b))
    assert_allclose([fitted_a, fitted_b], [a, b], rtol=1e-6)


def test_time_to_error_interpolates_measured_and_extrapolates_beyond():
    points = [(1.0, 0.4), (10.0, 0.1)]
    seconds, extrapolated = bench.time_to_error(points, 0.16, 0.0, 0.2)
    # log-log interpolation: 0.2 is half-way (in log) from 0.4 to 0.1 -> t = sqrt(1 * 10)
    assert_allclose(seconds, math.sqrt(10.0), rtol=1e-12)
    assert not extrapolated
    seconds, extrapolated = bench.time_to_error(points, 0.16, 0.0, 0.01)
    assert_allclose(seconds, 0.16 / 0.01 ** 2)           # a / (e^2 - b)
    assert extrapolated
    assert bench.time_to_error(points, 0.16, 0.02 ** 2, 0.01) == (math.inf, True)   # below the bias floor


def test_summary_headline_ratios():
    cone = [{"method": "Caustic Cone (Cycles)", "variant": "curve", "param": "samples", "value": s, "seconds_median": t,
             "render_seconds_median": t / 2, "rel_l2": e, "repeats": 1}
            for s, t, e in ((1, 1.0, 0.0505), (16, 2.0, 0.05))]
    spot = [{"method": "plain spot (Cycles)", "variant": "spot", "param": "samples", "value": s, "seconds_median": t,
             "render_seconds_median": t / 4, "rel_l2": 0.5, "repeats": 1} for s, t in ((1, 0.5), (16, 1.0))]
    brute = [{"method": "Mitsuba ptracer (physical lamp)", "variant": "ptracer", "param": "spp", "value": s, "seconds_median": t,
              "render_seconds_median": t, "rel_l2": math.sqrt(1.0 / t), "repeats": 1} for s, t in ((4, 4.0), (16, 16.0))]
    fits, headline = bench.summarize(cone + spot + brute)
    # the cheapest cone point within 5 % of its best error: 1 sample, 1 s, error 0.0505
    assert headline["cone_samples"] == 1 and headline["cone_seconds"] == 1.0
    assert_allclose(headline["speedup_vs_mitsuba"], 1.0 / 0.0505 ** 2, rtol=1e-6)   # err^2 = 1/t
    assert_allclose(headline["cost_vs_spot"], (1.0 / 2) / (0.5 / 4))
    assert_allclose(headline["cost_vs_spot_total"], 1.0 / 0.5)
    assert {f["method"] for f in fits} >= {"Mitsuba ptracer (physical lamp)", "Caustic Cone (Cycles)"}
    # a biased method never reaches an error below its bias floor
    biased = [dict(r, variant="biased", bias_floor=0.3) for r in brute]
    _, headline = bench.summarize(cone + biased)
    assert headline["speedup_vs_mitsuba"] == math.inf


def test_flux_bias_floor_bounds_the_relative_l2():
    rng = np.random.default_rng(1)
    truth = rng.random((16, 16)) + 0.1
    for scale in (0.5, 0.9, 1.3):
        image = scale * truth + 0.05 * rng.standard_normal(truth.shape)
        flux = image.sum() / truth.sum() - 1
        assert bench.flux_bias_floor(flux, truth) <= np.linalg.norm(image - truth) / np.linalg.norm(truth)


def test_downsample_is_a_block_mean():
    image = np.arange(16.0).reshape(4, 4)
    assert_allclose(bench.downsample(image, 2), [[2.5, 4.5], [10.5, 12.5]])
    with pytest.raises(ValueError):
        bench.downsample(image, 3)


def test_physical_lamp_flame_calibration_matches_bare_flame_analytic():
    """Both flame forms of the brute-force scene give Phi/(4 pi) cos^3/h^2 on the calibrated floor."""
    script = r"""
import math, sys, numpy as np
from caustic_cones.blender.bench import physical_lamp as pl
from caustic_cones.blender.headless import fresh_file
h, res, extent = 0.3, 16, 1.2
c = (np.arange(res) + 0.5) / res * extent - extent / 2
x, y = np.meshgrid(c, -c)
# pixel-average of the analytic map (the floor camera's box filter), 8 x 8 sub-samples
sub = (np.arange(8) + 0.5) / 8 * extent / res - extent / res / 2
expected = np.zeros((res, res))
for dx in sub:
    for dy in sub:
        d2 = (x + dx) ** 2 + (y + dy) ** 2 + h * h
        expected += 1 / (4 * math.pi) * h / d2 ** 1.5 / 64
for flame, samples in (("light", 16), ("mesh", 256)):
    scene = fresh_file()
    pl.add_flame(scene, (0, 0, h), 0.005, 1.0, flame=flame)
    pl.add_floor_receiver(scene, extent, res)
    pl.configure_cycles(scene, samples)
    image, _ = pl.render_floor(scene)
    print(flame, image.sum() / expected.sum(), np.linalg.norm(image - expected) / np.linalg.norm(expected))
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    values = {line.split()[0]: [float(v) for v in line.split()[1:]] for line in result.stdout.splitlines()
              if line.split() and line.split()[0] in ("light", "mesh")}
    # sphere light: exact up to float; emissive mesh: Monte Carlo noise of 256 spp (measured ~3 % L2)
    assert_allclose(values["light"], [1.0, 0.0], atol=0.01)
    assert_allclose(values["mesh"][0], 1.0, atol=0.03)
    assert values["mesh"][1] < 0.08


@pytest.mark.skipif(not os.path.isfile(TRUTH), reason=f"{TRUTH} not rendered")
def test_bench_quick_writes_every_table_and_plot(tmp_path):
    out = tmp_path / "bench"
    result = subprocess.run([sys.executable, "-m", "caustic_cones", "bench", "--quick", "--out", str(out)],
                            capture_output=True, text=True, cwd=ROOT, timeout=240)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["out"] == str(out)
    for name in ("bench.csv", "scaling.csv", "fits.csv", "machine.json", "bench.md", "error_vs_time.png",
                 "scaling.png"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "bench.csv", newline="") as stream:
        reader = csv.DictReader(stream)
        assert reader.fieldnames == bench.CSV_FIELDS
        rows = list(reader)
    # the any-fill rows time whole processes (bench_anyfill): no error, no bench resolution
    timed = {"floor-map process, any fill", "Caustic Cone lamp predicted at a fill (Blender)"}
    any_fill = [row for row in rows if row["method"] in timed]
    rows = [row for row in rows if row["method"] not in timed]
    assert len(any_fill) == len(bench_anyfill.QUICK_CASES) + len(bench_anyfill.QUICK_LAMP_FILLS)
    for row in any_fill:
        assert float(row["seconds_median"]) > 0 and "process CPU" in row["note"] and int(row["repeats"]) == 1
    sweep = bench.plan(quick=True)
    expected_points = (len(sweep["mitsuba"]) + sum(map(len, sweep["physical"].values())) + len(sweep["cone_samples"])
                       + len(sweep["spot_samples"]) + len(sweep["projector_samples"]) + len(sweep["eevee_spots"]) + 1)
    assert len(rows) == expected_points
    methods = {row["method"] for row in rows}
    assert methods == {"Mitsuba ptracer (physical lamp)", "Cycles path tracing (physical lamp)",
                       "Caustic Cone (Cycles)", "plain spot (Cycles)", "spot projecting the photo (Cycles)",
                       "Caustic Cone (analytic model)"}
    for row in rows:
        assert row["note"] == "" or not row["note"].startswith("did not run"), row
        assert int(row["repeats"]) == 1 and int(row["res"]) == sweep["res"]
        assert float(row["seconds_median"]) > 0
        assert math.isfinite(float(row["rel_l2"])) and math.isfinite(float(row["flux_error"]))
        assert math.isfinite(float(row["load1"]))
    with open(out / "scaling.csv", newline="") as stream:
        reader = csv.DictReader(stream)
        assert reader.fieldnames == bench.SCALING_FIELDS
        scaling = list(reader)
    lamp_rows = [r for r in scaling if r["axis"] == "lamps"]
    assert sorted({int(r["lamps"]) for r in lamp_rows}) == sweep["lamps"]
    assert all(float(r["seconds_median"]) > 0 for r in scaling)
    machine = json.loads((out / "machine.json").read_text())
    assert machine["nproc"] >= 1 and len(machine["loadavg_start"]) == 3 and machine["cpu"] is not None
    assert "cone_error" in machine["headline"]
