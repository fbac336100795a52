"""The bad-input corpus: every verb, file reader and public function given corrupt, truncated,
empty, binary, wrong-type, non-finite and absurd-size input.

Each case is one row: its kind, what reads the input (a CLI verb, a reader, a function), a name,
and ``build(tmp)``, which writes the case's inputs into the folder ``tmp`` and returns what to run.

* :class:`Cli` — ``build`` returns (argv, fragments): ``python -m caustic_cones ARGV`` must exit
  ``status`` (2) with one ``error:`` line on stderr holding every fragment (the file, the cause),
  no traceback, and ``tmp`` exactly as it was before the run (nothing written).
* :class:`Api` — ``build`` returns (call, fragments): ``call()`` must raise InputError, one line,
  holding every fragment.
* :class:`Answers` — ``build`` returns a callable that runs the case and asserts the right answer
  (inputs that are odd but valid: a finite map in bounded time, not a refusal).

``python tests/bad_input/corpus.py`` prints the corpus by kind and by target as a Markdown table
(the section of reports/bench/hard_cases.md is that output). test_corpus.py runs every row; the
Blender rows (`mosque`, `lux-map`, operators) are in tests/bad_input/test_blender.py.
"""
import importlib
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)
import inputs  # noqa: E402

KINDS = ("corrupt", "truncated", "empty", "binary", "wrong-type", "non-finite", "absurd-size", "missing",
         "out-of-range", "odd-but-valid", "output-is-input", "output-in-the-way", "output-busy", "full-disk")


@dataclass(frozen=True)
class Cli:
    kind: str
    target: str
    name: str
    build: Callable
    status: int = 2
    needs: str = ""          # a file of the repository the case copies (skipped where it is absent)
    argparse: bool = False   # argparse refuses it: its usage lines come before the one error line


@dataclass(frozen=True)
class Api:
    kind: str
    target: str
    name: str
    build: Callable
    needs: str = ""
    known_failure: str = ""  # a strict expected failure: why, and where it is being fixed


@dataclass(frozen=True)
class Script:
    """``python scenes/render.py ARGV``: ``build(tmp)`` returns (argv, fragments), run in ``tmp``; it must exit
    ``status`` with one ``error:`` line holding every fragment, no traceback, ``tmp`` as it was (a process per
    row: the script sets its own signal handlers; run by tests/scenes/test_render_door.py)."""
    kind: str
    target: str
    name: str
    build: Callable
    status: int = 2
    needs: str = ""          # "bpy": the row's .blend is built with bpy, or the script gets as far as opening it


@dataclass(frozen=True)
class Answers:
    kind: str
    target: str
    name: str
    build: Callable
    needs: str = ""
    slow: bool = False       # it runs a verb for long (`make check` leaves it out)


CASES = []


def case(row):
    CASES.append(row)
    return row


# --- damaging a file -------------------------------------------------------------------------------------------

def binary_bytes(n=512, seed=13):
    return bytes(np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8))


def truncate(path, fraction=0.5):
    data = Path(path).read_bytes()
    Path(path).write_bytes(data[:int(len(data) * fraction)])


def good_profile_dict():
    return inputs.ring_profile().to_dict()


def nested(depth):
    return "[" * depth + "]" * depth


# name -> (kind, text of a damaged profile file as bytes, fragment the message must hold besides the file)
def _profile_edit(**changes):
    data = good_profile_dict()
    for key, value in changes.items():
        if value is _DELETE:
            data.pop(key)
        else:
            data[key] = value
    return json.dumps(data).encode()


_DELETE = object()
_GOOD = json.dumps(good_profile_dict()).encode()
_N = len(good_profile_dict()["intensity"])

PROFILE_DAMAGE = {
    "truncated": ("truncated", _GOOD[:len(_GOOD) // 2], "not valid JSON"),
    "empty": ("empty", b"", "not valid JSON"),
    "binary": ("binary", binary_bytes(), "UTF-8"),
    "latin-1 text": ("corrupt", _GOOD.replace(b'"round"', '"r\u00f6und"'.encode("latin-1")), "UTF-8"),
    "a JSON list": ("wrong-type", b"[1, 2]", "expected a JSON object, got list"),
    "a JSON string": ("wrong-type", b'"profile"', "expected a JSON object, got str"),
    "null": ("wrong-type", b"null", "expected a JSON object, got NoneType"),
    "provenance a list": ("wrong-type", _profile_edit(provenance=[1, 2]), "provenance must be an object"),
    "provenance a string": ("wrong-type", _profile_edit(provenance="fitted"), "provenance must be an object"),
    "fixture a number": ("wrong-type", _profile_edit(fixture=3), "fixture must be a string"),
    "intensity strings": ("wrong-type", _profile_edit(intensity=["a"] * _N), "intensity must be an array of numbers"),
    "intensity null": ("wrong-type", _profile_edit(intensity=None), "list of numbers"),
    "intensity ragged": ("wrong-type", _profile_edit(intensity=[[1.0], [1.0, 2.0]] + [1.0] * (_N - 2)),
                         "intensity must be an array of numbers"),
    "intensity an object": ("wrong-type", _profile_edit(intensity={"a": 1}), "list of numbers"),
    "intensity NaN": ("non-finite", _profile_edit(intensity=[0.1, math.nan] + [0.1] * (_N - 2)), "intensity[1] is nan"),
    "intensity Infinity": ("non-finite", _profile_edit(intensity=[math.inf] + [0.1] * (_N - 1)), "intensity[0] is inf"),
    "intensity -Infinity": ("non-finite", _profile_edit(intensity=[0.1, -math.inf] + [0.1] * (_N - 2)),
                            "intensity[1] is -inf"),
    "intensities 1e300": ("absurd-size", _profile_edit(intensity=[1e300] * _N, intensity_low=None, intensity_high=None),
                          "absurd"),
    "intensity 1e10 once": ("absurd-size", _profile_edit(intensity=[1e10] + [0.1] * (_N - 1), intensity_low=None,
                                                         intensity_high=None), "absurd"),
    "all intensities zero": ("out-of-range", _profile_edit(intensity=[0.0] * _N, intensity_low=None,
                                                           intensity_high=None), "emits no light"),
    "a negative intensity": ("out-of-range", _profile_edit(intensity=[0.1, -0.1] + [0.1] * (_N - 2),
                                                           intensity_low=None, intensity_high=None), "negative"),
    "lengths differ": ("corrupt", _profile_edit(intensity=[0.1] * (_N - 1), intensity_low=None, intensity_high=None),
                       "samples"),
    "theta decreasing": ("corrupt", _profile_edit(theta_deg=list(np.linspace(180, 0, _N))), "increase"),
    "theta stops at 90 degrees": ("out-of-range", _profile_edit(theta_deg=list(np.linspace(0, 90, _N))), "span"),
    "one sample": ("absurd-size", _profile_edit(theta_deg=[0.0], intensity=[0.1], intensity_low=None,
                                                intensity_high=None), "at least 2"),
    "no intensity key": ("missing", _profile_edit(intensity=_DELETE), "missing keys ['intensity']"),
    "no theta key": ("missing", _profile_edit(theta_deg=_DELETE), "missing keys ['theta_deg']"),
    "fill 1.5": ("out-of-range", _profile_edit(fill=1.5), "fill"),
    "fill a word": ("wrong-type", _profile_edit(fill="high"), "fill must be a number, got 'high'"),
    "height -1": ("out-of-range", _profile_edit(height=-1.0), "height"),
    "source radius -1": ("out-of-range", _profile_edit(source_radius=-1.0), "source_radius"),
    "apex offset NaN": ("non-finite", _profile_edit(apex_offset=math.nan), "apex_offset"),
    "band NaN": ("non-finite", _profile_edit(intensity_low=[math.nan] * _N), "intensity_low"),
    "nested 100000 deep": ("absurd-size", nested(100000).encode(), "not valid JSON"),
    "apex offset of 401 digits": ("absurd-size", _profile_edit(apex_offset="@@").replace(b'"@@"', b"9" * 401),
                                  "apex_offset must be a number within the float range"),
    "apex offset of 5001 digits": ("absurd-size", _profile_edit(apex_offset="@@").replace(b'"@@"', b"9" * 5001),
                                   "digits"),
    "source radius 1e300": ("absurd-size", _profile_edit(source_radius=1e300), "source_radius"),
}
assert b"NaN" in PROFILE_DAMAGE["intensity NaN"][1] and b"NaN" in PROFILE_DAMAGE["apex offset NaN"][1]


def _profile_file(tmp, name):
    path = tmp / "bad.json"
    path.write_bytes(PROFILE_DAMAGE[name][1])
    return path


for _name, (_kind, _, _fragment) in PROFILE_DAMAGE.items():
    def _load(tmp, name=_name, fragment=_fragment):
        from caustic_cones.core.profile import CausticConeProfile

        path = _profile_file(tmp, name)
        return (lambda: CausticConeProfile.load_json(path)), [str(path), fragment]

    case(Api(_kind, "CausticConeProfile.load_json", f"profile JSON: {_name}", _load))


# the same damage where the verbs read profiles: among `floor-map --profiles`, `validate --fits`, `bench --profile`
FLOOR_MAP_PROFILE_CASES = ("truncated", "binary", "latin-1 text", "a JSON list", "provenance a list",
                           "intensity NaN", "intensities 1e300", "all intensities zero", "lengths differ", "empty",
                           "apex offset of 401 digits", "apex offset of 5001 digits", "source radius 1e300")
for _name in FLOOR_MAP_PROFILE_CASES:
    def _floor_map(tmp, name=_name):
        folder = Path(inputs.profile_folder(str(tmp / "profiles")))
        bad = folder / "round-0.9.json"
        bad.write_bytes(PROFILE_DAMAGE[name][1])
        return (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8",
                 "--profiles", folder, "--out", tmp / "map.exr"], [str(bad), PROFILE_DAMAGE[name][2]])

    case(Cli(PROFILE_DAMAGE[_name][0], "floor-map --profiles", f"a profile in the folder: {_name}", _floor_map))

for _name in ("truncated", "binary", "provenance a list", "intensity Infinity", "all intensities zero"):
    def _validate(tmp, name=_name):
        captures, fits = inputs.validation_inputs(str(tmp))
        bad = Path(fits) / "round-medium.json"
        bad.write_bytes(PROFILE_DAMAGE[name][1])
        return (["validate", "--captures", captures, "--fits", fits, "--out", tmp / "report", "--skip-hdr",
                 "--references", tmp / "none"], [str(bad), PROFILE_DAMAGE[name][2]])

    case(Cli(PROFILE_DAMAGE[_name][0], "validate --fits", f"a fitted profile: {_name}", _validate))

BENCH_TRUTH = os.path.join(inputs.ROOT, "captures", "round-high-fifteen_inch", "floor.exr")
for _name in ("truncated", "binary", "a JSON list", "intensities 1e300", "all intensities zero"):
    def _bench(tmp, name=_name):
        path = _profile_file(tmp, name)
        return (["bench", "--quick", "--profile", path, "--out", tmp / "bench"], [str(path), PROFILE_DAMAGE[name][2]])

    case(Cli(PROFILE_DAMAGE[_name][0], "bench --profile", f"the bench's profile: {_name}", _bench, needs=BENCH_TRUTH))


def _missing_profile(tmp):
    path = tmp / "absent.json"
    return ["bench", "--quick", "--profile", path, "--out", tmp / "bench"], [str(path), "no such file"]


case(Cli("missing", "bench --profile", "the bench's profile: no such file", _missing_profile, needs=BENCH_TRUTH))


def _profile_directory(tmp):
    from caustic_cones.core.profile import CausticConeProfile

    (tmp / "a.json").mkdir()
    return (lambda: CausticConeProfile.load_json(tmp / "a.json")), [str(tmp / "a.json"), "cannot read"]


case(Api("wrong-type", "CausticConeProfile.load_json", "profile JSON: a directory", _profile_directory))


# --- floor-map arguments ---------------------------------------------------------------------------------------

FLOOR_MAP_ARGUMENTS = [
    ("non-finite", "--fill", "nan"), ("non-finite", "--fill", "inf"), ("out-of-range", "--fill", "-0.1"),
    ("out-of-range", "--fill", "1.1"), ("non-finite", "--height", "nan"), ("non-finite", "--height", "inf"),
    ("out-of-range", "--height", "-1"), ("absurd-size", "--height", "1e300"), ("non-finite", "--tilt", "nan"),
    ("out-of-range", "--tilt", "90"), ("out-of-range", "--extent", "0"),
    ("out-of-range", "--extent", "-1"), ("non-finite", "--extent", "nan"), ("non-finite", "--extent", "inf"),
    ("out-of-range", "--res", "0"), ("out-of-range", "--res", "-5"), ("absurd-size", "--res", "100000"),
    ("out-of-range", "--samples", "0"), ("wrong-type", "--out", "map.png"),
]
for _kind, _option, _value in FLOOR_MAP_ARGUMENTS:
    def _argument(tmp, option=_option, value=_value):
        argv = {"--fixture": "round", "--fill": "0.5", "--height": "0.3", "--res": "8", "--out": str(tmp / "map.exr")}
        argv[option] = str(tmp / value) if option == "--out" else value
        return ["floor-map", *[x for pair in argv.items() for x in pair]], [option]

    case(Cli(_kind, "floor-map", f"{_option} {_value}", _argument))

for _kind, _option, _value in [("non-finite", "--tilt", "-inf"), ("wrong-type", "--res", "abc"), ("wrong-type", "--fill", "half"),
                               ("wrong-type", "--fixture", "teapot"), ("wrong-type", "--engine", "povray"),
                               ("wrong-type", "--res", "2.5")]:
    def _parse(tmp, option=_option, value=_value):
        argv = {"--fixture": "round", "--fill": "0.5", "--height": "0.3", "--res": "8", "--out": str(tmp / "map.exr")}
        argv[option] = value
        return ["floor-map", *[x for pair in argv.items() for x in pair]], [option.lstrip("-")]

    case(Cli(_kind, "floor-map", f"{_option} {_value}", _parse, argparse=True))


def _floor_map_answers(extent, tilt, seconds):
    def build(tmp):
        def check():
            import time

            from caustic_cones.cli import main
            from caustic_cones.core.exr import read_exr

            folder = inputs.profile_folder(str(tmp / "profiles"))
            start = time.perf_counter()
            status = main(["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "32",
                           "--extent", str(extent), "--tilt", str(tilt), "--profiles", folder,
                           "--out", str(tmp / "map.exr")])
            assert status == 0
            assert time.perf_counter() - start < seconds   # was 138 s (1e-4) and a 38.6 TiB allocation (1e-6)
            image = read_exr(str(tmp / "map.exr"))
            assert image.shape == (32, 32) and np.isfinite(image).all() and image.min() >= 0 and image.max() > 0
        return check
    return build


for _extent in (1e-4, 1e-6, 1e-9):
    for _tilt in (0, 30):
        case(Answers("odd-but-valid", "floor-map", f"--extent {_extent:g} --tilt {_tilt}: a finite map of what the "
                     "source blur leaves", _floor_map_answers(_extent, _tilt, 60)))


def _apparatus_via_floor_map(content, fragment):
    def build(tmp):
        path = tmp / "apparatus.toml"
        path.write_bytes(content)
        return (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8",
                 "--apparatus", path, "--out", tmp / "map.exr"], [str(path), fragment])
    return build


def _modes_follow_the_umask(argv_of):
    """Outputs get the mode a plain open() gives (0666 less the umask), not mkstemp's 0600: render farms and
    shared folders read them as another user."""
    def build(tmp):
        def check():
            from caustic_cones.cli import main

            argv, outputs = argv_of(tmp)
            previous = os.umask(0o022)
            try:
                assert main([str(a) for a in argv]) == 0
            finally:
                os.umask(previous)
            for path in outputs:
                assert os.stat(path).st_mode & 0o777 == 0o644, (path, oct(os.stat(path).st_mode))
        return check
    return build


def _floor_map_output(tmp):
    folder = inputs.profile_folder(str(tmp / "profiles"))
    return (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8", "--profiles", folder,
             "--out", tmp / "map.exr"], [tmp / "map.exr"])


def _synthesis_outputs(tmp):
    path = tmp / "analysis.json"
    path.write_text(json.dumps(analysis_dict()))
    return (["flicker", "synthesize", path, "--frames", "64", "--out", tmp / "out" / "series.npz", "--model-out",
             tmp / "model.json"], [tmp / "out" / "series.npz", tmp / "model.json"])


case(Answers("odd-but-valid", "floor-map", "the map's mode follows the umask (0644 under 022)",
             _modes_follow_the_umask(_floor_map_output)))
case(Answers("odd-but-valid", "flicker synthesize", "the series' and the model's modes follow the umask, in two "
             "folders", _modes_follow_the_umask(_synthesis_outputs)))


# --- the apparatus description ---------------------------------------------------------------------------------

def apparatus_text():
    from caustic_cones.core.apparatus import DEFAULT_PATH

    return Path(DEFAULT_PATH).read_text()


def _apparatus_edit(old, new):
    def content():
        text = apparatus_text()
        assert old in text, f"captures/apparatus.toml changed: {old!r} not found"
        return text.replace(old, new, 1).encode()
    return content


APPARATUS_DAMAGE = {
    "binary": ("binary", lambda: binary_bytes(), "UTF-8"),
    "empty": ("empty", lambda: b"", "materials"),
    "truncated": ("truncated", lambda: apparatus_text().encode()[:len(apparatus_text()) // 3], ""),
    "not TOML": ("corrupt", lambda: b"[materials\nglass_ior = 1.5\n", "not valid TOML"),
    "glass_ior a string": ("wrong-type", _apparatus_edit("glass_ior = ", 'glass_ior = "crown" #'), "glass_ior"),
    "glass_ior nan": ("non-finite", _apparatus_edit("glass_ior = ", "glass_ior = nan #"), "glass_ior"),
    "glass_ior inf": ("non-finite", _apparatus_edit("glass_ior = ", "glass_ior = inf #"), "glass_ior"),
    "glass_ior 0.5": ("out-of-range", _apparatus_edit("glass_ior = ", "glass_ior = 0.5 #"), "glass_ior"),
    "flame radius -1": ("out-of-range", _apparatus_edit("radius = 0.005", "radius = -1"), "flame.radius"),
}


for _name, (_kind, _content, _fragment) in APPARATUS_DAMAGE.items():
    def _load_apparatus(tmp, content=_content, fragment=_fragment):
        from caustic_cones.core.apparatus import load_apparatus

        path = tmp / "apparatus.toml"
        path.write_bytes(content())
        return (lambda: load_apparatus(path)), [str(path), fragment]

    case(Api(_kind, "load_apparatus", f"apparatus TOML: {_name}", _load_apparatus))

for _name in ("binary", "not TOML", "glass_ior nan", "empty"):
    def _rig(tmp, name=_name):
        kind, content, fragment = APPARATUS_DAMAGE[name]
        path = tmp / "apparatus.toml"
        path.write_bytes(content())
        return ["rig", "--apparatus", path, "--out", tmp / "captures"], [str(path), fragment]

    case(Cli(APPARATUS_DAMAGE[_name][0], "rig --apparatus", f"apparatus TOML: {_name}", _rig))

for _name in ("binary", "glass_ior a string", "truncated"):
    def _fm(tmp, name=_name):
        kind, content, fragment = APPARATUS_DAMAGE[name]
        return _apparatus_via_floor_map(content(), fragment)(tmp)

    case(Cli(APPARATUS_DAMAGE[_name][0], "floor-map --apparatus", f"apparatus TOML: {_name}", _fm))


def _apparatus_missing(tmp):
    from caustic_cones.core.apparatus import load_apparatus

    return (lambda: load_apparatus(tmp / "absent.toml")), [str(tmp / "absent.toml"), "no such file"]


def _apparatus_directory(tmp):
    from caustic_cones.core.apparatus import load_apparatus

    (tmp / "dir.toml").mkdir()
    return (lambda: load_apparatus(tmp / "dir.toml")), [str(tmp / "dir.toml"), "cannot read"]


case(Api("missing", "load_apparatus", "apparatus TOML: no such file", _apparatus_missing))
case(Api("wrong-type", "load_apparatus", "apparatus TOML: a directory", _apparatus_directory))


# --- rig arguments ---------------------------------------------------------------------------------------------

for _kind, _args, _fragment in [
        ("non-finite", ["--budget", "nan"], "--budget"), ("non-finite", ["--budget", "inf"], "--budget"),
        ("out-of-range", ["--budget", "0"], "--budget"), ("out-of-range", ["--budget", "-5"], "--budget"),
        ("non-finite", ["--target-noise", "nan"], "--target-noise"),
        ("out-of-range", ["--target-noise", "0"], "--target-noise"),
        ("out-of-range", ["--target-noise", "1.5"], "--target-noise"),
        ("wrong-type", ["--config", "round-high"], "--config"), ("wrong-type", ["--config", "teapot-high-ground"], "--config"),
        ("missing", ["--apparatus", "absent.toml"], "absent.toml")]:
    def _rig_args(tmp, args=_args, fragment=_fragment):
        args = [str(tmp / a) if a.endswith(".toml") else a for a in args]
        return ["rig", "--out", tmp / "captures", *args], [fragment]

    case(Cli(_kind, "rig", " ".join(_args), _rig_args))


# --- fit: meta.toml and the photographs ------------------------------------------------------------------------

def _fit_case(damage, fragments):
    def build(tmp):
        captures = inputs.capture_copy(str(tmp))
        folder = Path(captures) / os.path.basename(inputs.CAPTURE)
        extra = damage(folder)
        return (["fit", "--captures", captures, "--out", tmp / "fits"],
                [f(folder) if callable(f) else f for f in fragments] + list(extra or []))
    return build


def _meta_edit(pattern, replacement):
    def damage(folder):
        import re

        meta = folder / "meta.toml"
        text, count = re.subn(pattern, replacement, meta.read_text(), count=1, flags=re.M)
        assert count == 1, f"{meta}: {pattern!r} not found (the capture's notes changed)"
        meta.write_text(text)
    return damage


def _meta_bytes(content):
    def damage(folder):
        (folder / "meta.toml").write_bytes(content)
    return damage


def meta_path(folder):
    return str(folder / "meta.toml")


META_DAMAGE = {
    "binary": ("binary", _meta_bytes(binary_bytes()), "UTF-8"),
    "empty": ("empty", _meta_bytes(b""), "has no 'fixture'"),
    "not TOML": ("corrupt", _meta_bytes(b"fixture = \n"), "not valid TOML"),
    "truncated": ("truncated", lambda folder: truncate(folder / "meta.toml", 0.2), ""),
    "fixture teapot": ("wrong-type", _meta_edit(r'^fixture = .*$', 'fixture = "teapot"'), "teapot"),
    "fill a made-up level": ("wrong-type", _meta_edit(r'^fill = .*$', 'fill = "brimming"'), "brimming"),
    "height a made-up name": ("wrong-type", _meta_edit(r'^height = .*$', 'height = "attic"'), "attic"),
    "fill a number for the level": ("wrong-type", _meta_edit(r'^fill = .*$', 'fill = 0.5'), "fill"),
    "fill 7": ("out-of-range", _meta_edit(r'^fill_value = .*$', "fill_value = 7.0"), "fill"),
    "fill nan": ("non-finite", _meta_edit(r'^fill_value = .*$', "fill_value = nan"), "fill"),
    "gain a word": ("wrong-type", _meta_edit(r'^gain = .*$', 'gain = "high"'), "gain"),
    "gain -1": ("out-of-range", _meta_edit(r'^gain = .*$', "gain = -1.0"), "gain"),
    "gain inf": ("non-finite", _meta_edit(r'^gain = .*$', "gain = inf"), "gain"),
    "one exposure": ("absurd-size", _meta_edit(r'^exposures_s = .*$', "exposures_s = [1.0]"), "exposures"),
    "exposures words": ("wrong-type", _meta_edit(r'^exposures_s = .*$', 'exposures_s = ["1s", "8s"]'), "exposures"),
    "no meta.toml": ("missing", lambda folder: os.remove(folder / "meta.toml"), "meta.toml: missing"),
}

for _name, (_kind, _damage, _fragment) in META_DAMAGE.items():
    _where = [] if _name == "no meta.toml" else [meta_path]
    case(Cli(_kind, "fit (meta.toml)", f"meta.toml: {_name}", _fit_case(_damage, _where + [_fragment]),
             needs=inputs.CAPTURE))


def _photo(folder, exposure="1s", frame="lamp_on"):
    return folder / "photos" / f"{frame}_{exposure}.jpg"


def _photo_damage(change):
    def damage(folder):
        path = _photo(folder)
        change(path)
        return [str(path)]
    return damage


def _smaller(path):
    import cv2

    image = cv2.imread(str(path))
    cv2.imwrite(str(path), image[::2, ::2])


PHOTO_DAMAGE = {
    "truncated JPEG": ("truncated", _photo_damage(lambda p: truncate(p, 0.6)), "truncated"),
    "JPEG cut after its header": ("truncated", _photo_damage(lambda p: truncate(p, 0.02)), "truncated"),
    "empty JPEG": ("empty", _photo_damage(lambda p: p.write_bytes(b"")), "empty"),
    "binary in a .jpg": ("binary", _photo_damage(lambda p: p.write_bytes(binary_bytes())), "not a JPEG"),
    "a PNG named .jpg": ("wrong-type", _photo_damage(lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n" + binary_bytes())),
                         "not a JPEG"),
    "a photo of half the size": ("wrong-type", _photo_damage(_smaller), "the others"),
    "a photo missing": ("missing", lambda folder: os.remove(_photo(folder)) or [], "lamp_on at exposure 1 s is missing"),
    "a directory for a photo": ("wrong-type", _photo_damage(lambda p: (os.remove(p), p.mkdir())), "cannot read"),
}
for _name, (_kind, _damage, _fragment) in PHOTO_DAMAGE.items():
    case(Cli(_kind, "fit (photographs)", f"photograph: {_name}", _fit_case(_damage, [_fragment]), needs=inputs.CAPTURE))


# --- fit: what a user's camera brings (docs/capture.md) ---------------------------------------------------------

def _user_camera(lux_point=(0.3, 0.0), listed=True):
    """The capture's notes as a user of an unknown camera writes them: no gain, no exposure list, a lux reading;
    the times (the rig's JPEGs carry no EXIF) in photos/exposures.toml when ``listed``."""
    def damage(folder):
        import re

        meta = folder / "meta.toml"
        text = re.sub(r"^(gain|exposures_s|sheet_transmittance) = .*$\n", "", meta.read_text(), flags=re.M)
        meta.write_text(text + f"\n[lux_meter]\npoint_m = [{lux_point[0]}, {lux_point[1]}]\nlamp_on_lux = 3.0\n"
                               "lamp_off_lux = 0.2\nflame_lumens = 10.0\n")
        if listed:
            lines = [f'"{p.name}" = {_exposure_in_name(p)}' for p in sorted((folder / "photos").glob("*.jpg"))]
            (folder / "photos" / "exposures.toml").write_text("\n".join(lines) + "\n")
    return damage


def _exposure_in_name(path):
    return float(path.stem.rsplit("_", 1)[1].rstrip("s"))


def _then(*damages):
    def damage(folder):
        extra = []
        for step in damages:
            extra += step(folder) or []
        return extra
    return damage


def _with_exif(exposure):
    def damage(folder):
        import importlib

        rig_photos = importlib.import_module("caustic_cones.rig.photos")
        path = _photo(folder)
        data = path.read_bytes()
        path.write_bytes(data[:2] + rig_photos.exif_segment(exposure) + data[2:])
        return [str(path)]
    return damage


def _keep_one_exposure(folder):
    for path in (folder / "photos").glob("*.jpg"):
        if not path.name.endswith("_1s.jpg"):
            path.unlink()
    listed = folder / "photos" / "exposures.toml"
    listed.write_text("".join(line + "\n" for line in listed.read_text().splitlines() if "_1s.jpg" in line))


def _all_white(folder):
    import cv2

    for path in (folder / "photos").glob("*.jpg"):
        image = cv2.imread(str(path))
        cv2.imwrite(str(path), np.full_like(image, 255))


def _no_markers(folder):
    import cv2

    for path in (folder / "photos").glob("*.jpg"):
        cv2.imwrite(str(path), cv2.GaussianBlur(cv2.imread(str(path)), (0, 0), 6.0))


def _swap_markers(folder):
    """Markers 0 and 1 exchanged in every photograph (same pose in all: the boxes of the first one)."""
    import cv2

    photos = sorted((folder / "photos").glob("lamp_off_8s.jpg")) + sorted((folder / "photos").glob("*.jpg"))
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    image = cv2.imread(str(photos[0]))
    found = {}
    for mirrored in (False, True):
        corners, ids, _ = detector.detectMarkers(image[:, ::-1] if mirrored else image)
        for marker_id, quad in zip([] if ids is None else ids.ravel(), corners):
            quad = quad.reshape(4, 2)
            if mirrored:
                quad[:, 0] = image.shape[1] - 1 - quad[:, 0]
            found.setdefault(int(marker_id), quad)
    assert 0 in found and 1 in found, "the capture's markers 0 and 1 are not detected"
    half = int(max(np.ptp(found[i], axis=0).max() for i in (0, 1)) * 0.7)
    boxes = [tuple(np.round(found[i].mean(axis=0)).astype(int)) for i in (0, 1)]
    for path in photos[1:]:
        image = cv2.imread(str(path))
        (x0, y0), (x1, y1) = boxes
        a = image[y0 - half:y0 + half, x0 - half:x0 + half].copy()
        image[y0 - half:y0 + half, x0 - half:x0 + half] = image[y1 - half:y1 + half, x1 - half:x1 + half]
        image[y1 - half:y1 + half, x1 - half:x1 + half] = a
        cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 95])


def _photos_folder(folder):
    return str(folder / "photos")


CAMERA_DAMAGE = {
    "no exposure time anywhere (no EXIF, no list)": (
        "missing", _user_camera(listed=False), [_photos_folder, "no exposure time"]),
    "EXIF contradicting the listed time": (
        "corrupt", _with_exif(0.125), ["EXIF ExposureTime 0.125 s contradicts", "1 s"]),
    "a bracket of one exposure": (
        "absurd-size", _then(_user_camera(), _keep_one_exposure), [_photos_folder, "response cannot be recovered"]),
    "every frame clipped": ("out-of-range", _then(_user_camera(), _all_white), [_photos_folder, "saturated"]),
    "markers not found": ("missing", _no_markers, [_photos_folder, "not found in any photograph"]),
    "markers in an impossible layout": ("corrupt", _swap_markers, [_photos_folder, "impossible layout"]),
    "a lux reading off the sheet": (
        "out-of-range", _user_camera(lux_point=(0.9, 0.0)), [meta_path, "lux_meter.point_m", "outside the sheet"]),
}
for _name, (_kind, _damage, _fragments) in CAMERA_DAMAGE.items():
    case(Cli(_kind, "fit (a user's camera)", f"photographs: {_name}", _fit_case(_damage, _fragments),
             needs=inputs.CAPTURE))


# --- validate: its other inputs --------------------------------------------------------------------------------

def _validate_case(damage, fragments, extra_args=()):
    def build(tmp):
        captures, fits = inputs.validation_inputs(str(tmp))
        more = damage(Path(captures), Path(fits)) or []
        return (["validate", "--captures", captures, "--fits", fits, "--out", tmp / "report", "--skip-hdr",
                 "--references", tmp / "none", *extra_args], list(fragments) + more)
    return build


def _damage_exr(which, change):
    def damage(captures, fits):
        path = (captures / "round-high-six_inch" / "floor.exr") if which == "truth" else (
            fits / "measured" / "round-high-six_inch.exr")
        change(path)
        return [str(path)]
    return damage


def _no_captures(captures, fits):
    path = fits / "round-high.json"
    data = json.loads(path.read_text())
    del data["provenance"]["captures"]
    path.write_text(json.dumps(data))
    return [str(path)]


for _kind, _name, _damage, _fragment in [
        ("truncated", "truth EXR truncated", _damage_exr("truth", lambda p: truncate(p, 0.5)), "truncated"),
        ("binary", "truth EXR binary", _damage_exr("truth", lambda p: p.write_bytes(binary_bytes())), "not a readable image"),
        ("empty", "measured EXR empty", _damage_exr("measured", lambda p: p.write_bytes(b"")), "not a readable image"),
        ("missing", "truth EXR missing", _damage_exr("truth", os.remove), "no such file"),
        ("missing", "fitted profile without its captures", _no_captures, "provenance.captures"),
        ("missing", "no fitted profiles", lambda c, f: [os.remove(p) for p in f.glob("*.json")] and [str(f)],
         "no fitted profiles")]:
    case(Cli(_kind, "validate", _name, _validate_case(_damage, [_fragment])))


# --- flicker analyze -------------------------------------------------------------------------------------------

def _frames_case(damage, fragments, fps="30"):
    def build(tmp):
        folder = Path(inputs.flame_frames(str(tmp / "frames")))
        more = damage(folder) or []
        argv = ["flicker", "analyze", folder, "--out", tmp / "analysis.json"]
        if fps is not None:
            argv += ["--fps", fps]
        return argv, list(fragments) + more
    return build


def _frame(folder, k=40):
    return folder / f"frame_{k:04d}.png"


def _other_size(folder):
    import cv2

    cv2.imwrite(str(_frame(folder)), np.zeros((40, 60, 3), np.uint8))
    return [str(_frame(folder)), "60x40"]


def _jpeg_frames_then_truncate(folder):
    import cv2

    for path in sorted(folder.glob("*.png")):
        cv2.imwrite(str(path.with_suffix(".jpg")), cv2.imread(str(path)))
        path.unlink()
    bad = folder / "frame_0040.jpg"
    truncate(bad, 0.5)
    return [str(bad)]


def _still(folder):
    first = _frame(folder, 0).read_bytes()
    for path in folder.glob("*.png"):
        path.write_bytes(first)
    return [str(folder)]


for _kind, _name, _damage, _fragments, _fps in [
        ("non-finite", "--fps inf", lambda f: None, ["--fps", "inf"], "inf"),
        ("non-finite", "--fps nan", lambda f: None, ["--fps", "nan"], "nan"),
        ("absurd-size", "--fps 1e-300", lambda f: None, ["--fps", "1e-300"], "1e-300"),
        ("absurd-size", "--fps 1e300", lambda f: None, ["--fps"], "1e300"),
        ("out-of-range", "--fps 0", lambda f: None, ["--fps"], "0"),
        ("out-of-range", "--fps -30", lambda f: None, ["--fps"], "-30"),
        ("out-of-range", "--fps 2 (Nyquist below the 1 Hz search)", lambda f: None, ["--fps"], "2"),
        ("missing", "a frame folder without --fps", lambda f: None, ["--fps"], None),
        ("wrong-type", "a frame of another size", _other_size, ["frame is"], "30"),
        ("truncated", "a truncated JPEG frame", _jpeg_frames_then_truncate, ["truncated"], "30"),
        ("binary", "a binary frame", lambda f: _write(_frame(f), binary_bytes()), ["not a readable frame"], "30"),
        ("empty", "an empty frame", lambda f: _write(_frame(f), b""), ["empty"], "30"),
        ("absurd-size", "ten frames", lambda f: [p.unlink() for p in sorted(f.glob("*.png"))[10:]] and [str(f)],
         ["10 frames"], "30"),
        ("empty", "a folder without frames", lambda f: [p.unlink() for p in f.glob("*.png")] and [str(f)],
         ["no image frames"], "30"),
        ("corrupt", "every frame black", lambda f: [p.write_bytes(_black_png()) for p in f.glob("*.png")] and [str(f)],
         ["no flame"], "30"),
        ("corrupt", "every frame the same", _still, ["same in all"], "30")]:
    case(Cli(_kind, "flicker analyze", _name, _frames_case(_damage, _fragments, _fps)))


def _write(path, content):
    path.write_bytes(content)
    return [str(path)]


def _black_png():
    import cv2

    return cv2.imencode(".png", np.zeros((32, 48, 3), np.uint8))[1].tobytes()


def _video_case(content, kind, fragment):
    def build(tmp):
        path = tmp / "flame.mp4"
        if content is not None:
            path.write_bytes(content() if callable(content) else content)
        return ["flicker", "analyze", path, "--out", tmp / "analysis.json"], [str(path), fragment]
    return build


FLAME_VIDEO = os.path.join(inputs.ROOT, "captures", "round-high-fifteen_inch", "flame.mp4")
for _kind, _name, _content, _fragment in [
        ("binary", "a binary .mp4", binary_bytes(4096), "cannot open"),
        ("empty", "an empty .mp4", b"", "cannot open"),
        ("missing", "no such video", None, "no such video"),
        ("truncated", "an .mp4 cut to its first 2 kB", lambda: Path(FLAME_VIDEO).read_bytes()[:2048], "cannot open")]:
    case(Cli(_kind, "flicker analyze (video)", _name, _video_case(_content, _kind, _fragment),
             needs=FLAME_VIDEO if callable(_content) else ""))


# --- flicker synthesize ----------------------------------------------------------------------------------------

def analysis_dict():
    from caustic_cones.flicker.analyze import FlickerAnalysis

    rng = np.random.default_rng(3)
    n = 256
    t = np.arange(n) / 30.0
    brightness = 1 + 0.1 * np.sin(2 * np.pi * 8 * t) + 0.02 * rng.standard_normal(n)
    return FlickerAnalysis(fps=30.0, brightness=brightness, height_px=20 + 2 * np.sin(2 * np.pi * 8 * t + 0.3)
                           + 0.1 * rng.standard_normal(n), width_px=8 + 0.2 * rng.standard_normal(n),
                           lean_px=0.3 * rng.standard_normal(n), source="synthetic").to_dict()


def _synthesize(content, args, kind, fragments):
    def build(tmp):
        path = tmp / "analysis.json"
        data = content() if callable(content) else content
        path.write_bytes(data if isinstance(data, bytes) else json.dumps(data).encode())
        return (["flicker", "synthesize", path, "--out", tmp / "series.json", *args],
                [f.replace("{path}", str(path)) for f in fragments])
    return build


def _analysis_bytes():
    return json.dumps(analysis_dict()).encode()


def _analysis_with(**changes):
    def content():
        data = analysis_dict()
        data.update(changes)
        return data
    return content


for _kind, _name, _content, _args, _fragments in [
        ("truncated", "analysis truncated", lambda: _analysis_bytes()[:1000], [], ["{path}", "not valid JSON"]),
        ("empty", "analysis empty", b"", [], ["{path}", "not valid JSON"]),
        ("binary", "analysis binary", binary_bytes(), [], ["{path}", "not a UTF-8 text file"]),
        ("wrong-type", "analysis a list", b"[1, 2, 3]", [], ["{path}", "kind"]),
        ("wrong-type", "analysis of another kind", _analysis_with(kind="caustic_cones.profile"), [], ["{path}", "kind"]),
        ("non-finite", "analysis fps NaN", _analysis_with(fps=math.nan), [], ["{path}", "fps"]),
        ("absurd-size", "analysis fps 1e300", _analysis_with(fps=1e300), [], ["{path}", "fps"]),
        ("missing", "analysis without series", lambda: {k: v for k, v in analysis_dict().items() if k != "series"},
         [], ["{path}", "series"]),
        ("wrong-type", "analysis series a string", _analysis_with(series="brightness"), [], ["{path}", "series"]),
        ("out-of-range", "--frames 0", _analysis_bytes, ["--frames", "0"], ["--frames"]),
        ("out-of-range", "--count 0", _analysis_bytes, ["--count", "0"], ["--count"]),
        ("absurd-size", "--frames 1e9", _analysis_bytes, ["--frames", "1000000000"], ["--frames", "1000000000"]),
        ("absurd-size", "--count 1e6 of 1000 frames", _analysis_bytes, ["--count", "1000000"], ["--count", "1000000"]),
        ("out-of-range", "--fps 0", _analysis_bytes, ["--fps", "0"], ["--fps"]),
        ("non-finite", "--fps inf", _analysis_bytes, ["--fps", "inf"], ["--fps"]),
        ("non-finite", "--fps nan", _analysis_bytes, ["--fps", "nan"], ["--fps"]),
        ("out-of-range", "--fps above the video's", _analysis_bytes, ["--fps", "60"], ["faster"]),
        ("absurd-size", "--fps 1e-300", _analysis_bytes, ["--fps", "1e-300"], ["--fps"])]:
    case(Cli(_kind, "flicker synthesize", _name, _synthesize(_content, _args, _kind, _fragments)))


# --- bench arguments -------------------------------------------------------------------------------------------

for _kind, _args, _fragment in [("out-of-range", ["--repeats", "0"], "--repeats"),
                                ("out-of-range", ["--repeats", "-3"], "--repeats"),
                                ("wrong-type", ["--config", "teapot"], "--config"),
                                ("wrong-type", ["--only", "raytracer"], "--only")]:
    def _bench_args(tmp, args=_args, fragment=_fragment):
        return ["bench", "--quick", "--out", tmp / "bench", *args], [fragment.lstrip("-")]

    case(Cli(_kind, "bench", " ".join(_args), _bench_args, argparse=_args[0] == "--only"))


# --- the Python API: irradiance on planes, profiles, EXR -------------------------------------------------------

def _on_ring_profile(module, call, fragment):
    """A case calling ``call(caustic_cones.<module>, the ring profile)`` (the module imported when the case runs)."""
    def build(tmp):
        target = importlib.import_module(f"caustic_cones.{module}")
        profile = inputs.ring_profile()
        return (lambda: call(target, profile)), [fragment]
    return build


for _kind, _name, _call, _fragment in [
        ("non-finite", "profile_floor_map power=nan", lambda p, pr: p.profile_floor_map(pr, 1.0, power=math.nan), "power"),
        ("non-finite", "profile_floor_map power=inf", lambda p, pr: p.profile_floor_map(pr, 1.0, power=math.inf), "power"),
        ("out-of-range", "profile_floor_map power=-1", lambda p, pr: p.profile_floor_map(pr, 1.0, power=-1.0), "power"),
        ("out-of-range", "profile_floor_map power=0", lambda p, pr: p.profile_floor_map(pr, 1.0, power=0.0), "power"),
        ("wrong-type", "profile_floor_map power='1'", lambda p, pr: p.profile_floor_map(pr, 1.0, power="one"), "power"),
        ("non-finite", "profile_floor_map apex_height=nan", lambda p, pr: p.profile_floor_map(pr, math.nan), "apex height"),
        ("non-finite", "profile_floor_map apex_height=inf", lambda p, pr: p.profile_floor_map(pr, math.inf), "apex height"),
        ("out-of-range", "profile_floor_map extent=0", lambda p, pr: p.profile_floor_map(pr, 1.0, extent=0.0), "extent"),
        ("non-finite", "profile_floor_map extent=nan", lambda p, pr: p.profile_floor_map(pr, 1.0, extent=math.nan), "extent"),
        ("out-of-range", "profile_floor_map res=0", lambda p, pr: p.profile_floor_map(pr, 1.0, res=0), "res"),
        ("wrong-type", "profile_floor_map res=2.5", lambda p, pr: p.profile_floor_map(pr, 1.0, res=2.5), "res"),
        ("wrong-type", "profile_floor_map res=True", lambda p, pr: p.profile_floor_map(pr, 1.0, res=True), "res"),
        ("absurd-size", "profile_floor_map res=100000", lambda p, pr: p.profile_floor_map(pr, 1.0, res=100000), "points at once"),
        ("absurd-size", "profile_floor_map supersample=1000", lambda p, pr: p.profile_floor_map(pr, 1.0, res=64, supersample=1000),
         "points at once"),
        ("out-of-range", "profile_floor_map supersample=0", lambda p, pr: p.profile_floor_map(pr, 1.0, supersample=0), "supersample"),
        ("non-finite", "profile_floor_map tilt=nan", lambda p, pr: p.profile_floor_map(pr, 1.0, tilt=math.nan), "tilt"),
        ("out-of-range", "profile_floor_map tilt=pi/2", lambda p, pr: p.profile_floor_map(pr, 1.0, tilt=math.pi / 2), "tilt"),
        ("non-finite", "irradiance_at power=nan", lambda p, pr: p.irradiance_at(pr, (0, 0, 1), np.zeros((2, 3)),
                                                                                (0, 0, 1), math.nan), "power"),
        ("non-finite", "irradiance_at apex nan", lambda p, pr: p.irradiance_at(pr, (0, math.nan, 1), np.zeros((2, 3)),
                                                                               (0, 0, 1)), "apex"),
        ("corrupt", "irradiance_at normal not unit", lambda p, pr: p.irradiance_at(pr, (0, 0, 1), np.zeros((2, 3)),
                                                                                   (0, 0, 2)), "normal"),
        ("wrong-type", "irradiance_at apex of 2 numbers", lambda p, pr: p.irradiance_at(pr, (0, 1), np.zeros((2, 3)),
                                                                                        (0, 0, 1)), "apex"),
        ("out-of-range", "level_floor_irradiance depth=0", lambda p, pr: p.level_floor_irradiance(pr, 0.1, 0.0),
         "depth"),
        ("non-finite", "level_floor_irradiance depth=nan", lambda p, pr: p.level_floor_irradiance(pr, 0.1, math.nan),
         "depth"),
        ("non-finite", "level_floor_irradiance power=inf", lambda p, pr: p.level_floor_irradiance(pr, 0.1, 1.0,
                                                                                                  math.inf), "power")]:
    case(Api(_kind, "core.planes", _name, _on_ring_profile("core.planes", _call, _fragment)))


def _scaled(factor):
    def build(tmp):
        profile = inputs.ring_profile()
        return (lambda: profile.scaled(factor)), ["scale factor"]
    return build


for _factor, _kind in ((math.nan, "non-finite"), (math.inf, "non-finite"), (-1.0, "out-of-range")):
    case(Api(_kind, "CausticConeProfile.scaled", f"scaled({_factor})", _scaled(_factor)))


def _exr(change, kind, fragment):
    def build(tmp):
        from caustic_cones.core.exr import read_exr, write_exr

        path = tmp / "map.exr"
        write_exr(str(path), np.ones((16, 16)))
        change(path)
        return (lambda: read_exr(str(path))), [str(path), fragment]
    return build


for _kind, _name, _change, _fragment in [
        ("truncated", "truncated", lambda p: truncate(p, 0.5), ""),
        ("empty", "empty", lambda p: p.write_bytes(b""), "not a readable image"),
        ("binary", "binary", lambda p: p.write_bytes(binary_bytes()), "not a readable image"),
        ("missing", "no such file", os.remove, "no such file")]:
    case(Api(_kind, "read_exr", f"EXR: {_name}", _exr(_change, _kind, _fragment)))


def _read_ies(edit, fragment):
    def build(tmp):
        from caustic_cones.core.ies import read_ies

        path = tmp / "lamp.ies"
        path.write_bytes(_ies_text(edit)())
        return (lambda: read_ies(str(path))), [str(path), fragment]
    return build


for _kind, _name, _edit, _fragment in [
        ("non-finite", "[_FLAME_POWER_W] inf", lambda t: t.replace("[_FLAME_POWER_W] 1", "[_FLAME_POWER_W] inf"),
         "flame power inf W must be a finite number > 0"),
        ("out-of-range", "candela multiplier 0", lambda t: _ies_multiplier_zero(t), "the lamp emits no light")]:
    case(Api(_kind, "read_ies", f"IES: {_name}", _read_ies(_edit, _fragment)))
for _kind, _name, _edit, _fragment in [
        ("truncated", "cut in half", lambda t: t[:len(t) // 2], "the file ends before"),
        ("empty", "empty", lambda t: "", "empty"),
        ("corrupt", "a candela value in words", lambda t: t.rstrip().rsplit(None, 1)[0] + " lots\n", "not a number"),
        ("non-finite", "[_FLAME_POWER_W] nan", lambda t: t.replace("[_FLAME_POWER_W] 1", "[_FLAME_POWER_W] nan"),
         "flame power"),
        ("out-of-range", "[_FLAME_POWER_W] -1", lambda t: t.replace("[_FLAME_POWER_W] 1", "[_FLAME_POWER_W] -1"),
         "flame power")]:
    case(Api(_kind, "read_ies", f"IES: {_name}", _read_ies(_edit, _fragment)))


def _write_exr_nan(tmp):
    from caustic_cones.core.exr import write_exr

    return (lambda: write_exr(str(tmp / "out.exr"), np.full((4, 4), math.nan))), ["non-finite"]


case(Api("non-finite", "write_exr", "a map with NaN", _write_exr_nan))


def _images(content, kind, fragment, name="photo.jpg"):
    def build(tmp):
        from caustic_cones.core.images import read_image

        path = tmp / name
        if content is not None:
            path.write_bytes(content)
        return (lambda: read_image(path)), [str(path), fragment]
    return build


def _jpeg_bytes():
    import cv2

    return cv2.imencode(".jpg", np.full((64, 64, 3), 128, np.uint8))[1].tobytes()


for _kind, _name, _content, _fragment in [
        ("truncated", "JPEG truncated", _jpeg_bytes()[:300], "truncated"),
        ("empty", "JPEG empty", b"", "empty"),
        ("binary", "JPEG binary", binary_bytes(), "not a JPEG"),
        ("missing", "no such photograph", None, "cannot read"),
        ("binary", "PNG binary", binary_bytes(), "not a readable image")]:
    case(Api(_kind, "core.images.read_image", _name,
             _images(_content, _kind, _fragment, "frame.png" if _name.startswith("PNG") else "photo.jpg")))


def _flicker_model(changes, fragment, kind):
    def build(tmp):
        from caustic_cones.flicker.model import FlickerModel
        from caustic_cones.flicker.analyze import FlickerAnalysis

        data = FlickerModel.from_analysis(FlickerAnalysis.from_dict(analysis_dict())).to_dict()
        data.update(changes)
        return (lambda: FlickerModel.from_dict(data)), [fragment]
    return build


for _kind, _name, _changes, _fragment in [("non-finite", "fps NaN", {"fps": math.nan}, "fps"),
                                          ("non-finite", "fps inf", {"fps": math.inf}, "fps"),
                                          ("out-of-range", "fps 0", {"fps": 0.0}, "fps")]:
    case(Api(_kind, "FlickerModel.from_dict", _name, _flicker_model(_changes, _fragment, _kind)))


# --- the near field: the crossing cone on planes (lamp_profiles.near_field.splat, on core.planes.Plane), its ----
# --- coaxial lights (lamp_profiles.near_field.coaxial) -----------------------------------------------------------

def _level_plane():
    from caustic_cones.core.planes import Plane
    return Plane.tilted(0.0)


for _kind, _name, _call, _fragment in [
        ("non-finite", "plane_map flame_z=nan", lambda n, pr: n.plane_map(pr, math.nan, _level_plane()), "flame_z"),
        ("non-finite", "plane_map extent=inf", lambda n, pr: n.plane_map(pr, 1.0, _level_plane(), math.inf), "extent"),
        ("out-of-range", "plane_map res=0", lambda n, pr: n.plane_map(pr, 1.0, _level_plane(), 1.0, 0), "res"),
        ("absurd-size", "plane_map res=100000", lambda n, pr: n.plane_map(pr, 1.0, _level_plane(), 1.0, 100000),
         "direction cells")]:
    case(Api(_kind, "lamp_profiles.near_field.splat", _name,
             _on_ring_profile("lamp_profiles.near_field.splat", _call, _fragment)))

for _kind, _name, _call, _fragment in [
        ("corrupt", "Plane normal not unit", lambda p, pr: p.Plane((0, 0, 0), (0, 0, 2), (1, 0, 0), (0, 1, 0)),
         "normal"),
        ("corrupt", "Plane axes not orthogonal", lambda p, pr: p.Plane((0, 0, 0), (0, 0, 1), (1, 0, 0), (1, 0, 0)),
         "orthogonal"),
        ("non-finite", "Plane.tilted tilt=nan", lambda p, pr: p.Plane.tilted(math.nan), "tilt"),
        ("wrong-type", "Plane origin of 2 numbers", lambda p, pr: p.Plane((0, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0)),
         "origin")]:
    case(Api(_kind, "core.planes", _name, _on_ring_profile("core.planes", _call, _fragment)))

for _kind, _name, _call, _fragment in [
        ("non-finite", "coaxial_lights tolerance=nan", lambda n, pr: n.coaxial_lights(pr, tolerance=math.nan),
         "tolerance"),
        ("out-of-range", "coaxial_lights tolerance=0", lambda n, pr: n.coaxial_lights(pr, tolerance=0.0), "tolerance"),
        ("out-of-range", "coaxial_lights max_lights=0", lambda n, pr: n.coaxial_lights(pr, max_lights=0),
         "max_lights"),
        ("wrong-type", "coaxial_lights max_lights=2.5", lambda n, pr: n.coaxial_lights(pr, max_lights=2.5),
         "max_lights"),
        ("out-of-range", "coaxial_lights flame_z=-1", lambda n, pr: n.coaxial_lights(pr, flame_z=-1.0), "flame_z"),
        ("wrong-type", "coaxial_lights of a name", lambda n, pr: n.coaxial_lights("round-high"), "CausticConeProfile")]:
    case(Api(_kind, "lamp_profiles.near_field.coaxial", _name,
             _on_ring_profile("lamp_profiles.near_field.coaxial", _call, _fragment)))


# --- every number of every file format, systematically -----------------------------------------------------------
# The attacker's grid: each numeric key of each format given each kind of bad value. A JSON or TOML writer
# cannot write an integer past Python's digit limit, so integers go in as placeholders replaced in the text.

BIG_INTEGER = "9" * 401         # past the float range: float() overflows
HUGE_INTEGER = "9" * 5001       # past Python's limit on the digits int() reads from text
BAD_VALUES = {                  # name -> (kind, value as the writers take it)
    "NaN": ("non-finite", math.nan),
    "inf": ("non-finite", math.inf),
    "-inf": ("non-finite", -math.inf),
    "1e300": ("absurd-size", 1e300),
    "-1e300": ("absurd-size", -1e300),
    "-1": ("out-of-range", -1.0),
    "a string": ("wrong-type", "12"),
    "a list": ("wrong-type", [1.0]),
    "an object": ("wrong-type", {"value": 1.0}),
    "true": ("wrong-type", True),
    "401 digits": ("absurd-size", "@@BIG@@"),
}


def _with_integers(text):
    return text.replace('"@@BIG@@"', BIG_INTEGER).replace('"@@HUGE@@"', HUGE_INTEGER)


def _json_text(data):
    return _with_integers(json.dumps(data)).encode()


def _toml_text(data):
    import tomli_w

    return _with_integers(tomli_w.dumps(data)).encode()


def _set(data, path, value):
    """``data`` (nested dicts and lists) with the leaf at ``path`` (keys and indices) replaced."""
    import copy

    data = copy.deepcopy(data)
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return data


def _dotted(path):
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


# a profile's scalars: each bad value refused naming the key (an apex 1 m above the flame is a lamp)
for _key in ("apex_offset", "source_radius", "fill", "height"):
    for _value_name, (_kind, _value) in BAD_VALUES.items():
        if (_key, _value_name) == ("apex_offset", "-1"):
            continue

        def _profile_scalar(tmp, key=_key, value=_value):
            from caustic_cones.core.profile import CausticConeProfile

            path = tmp / "profile.json"
            path.write_bytes(_json_text(_set(good_profile_dict(), [key], value)))
            return (lambda: CausticConeProfile.load_json(path)), [str(path), key]

        case(Api(_kind, "CausticConeProfile.load_json", f"{_key} {_value_name}", _profile_scalar))


def _profile_with_bands():
    data = good_profile_dict()
    data["intensity_low"] = [0.9 * v for v in data["intensity"]]
    data["intensity_high"] = [1.1 * v for v in data["intensity"]]
    return data


# a profile's sample arrays: one bad sample, or the whole key of the wrong kind
for _key in ("theta_deg", "intensity", "intensity_low", "intensity_high"):
    for _value_name in ("NaN", "inf", "1e300", "a string", "a list", "an object", "401 digits"):
        def _profile_sample(tmp, key=_key, value=BAD_VALUES[_value_name][1]):
            from caustic_cones.core.profile import CausticConeProfile

            path = tmp / "profile.json"
            path.write_bytes(_json_text(_set(_profile_with_bands(), [key, 2], value)))
            return (lambda: CausticConeProfile.load_json(path)), [str(path), key.replace("_deg", "")]

        case(Api(BAD_VALUES[_value_name][0], "CausticConeProfile.load_json", f"{_key}[2] {_value_name}",
                 _profile_sample))
    for _value_name, _value in (("a string", "0, 1, 2"), ("an object", {"0": 1.0}), ("a number", 1.0),
                                ("true", True), ("empty", [])):
        def _profile_array(tmp, key=_key, value=_value):
            from caustic_cones.core.profile import CausticConeProfile

            path = tmp / "profile.json"
            path.write_bytes(_json_text(_set(_profile_with_bands(), [key], value)))
            return (lambda: CausticConeProfile.load_json(path)), [str(path), key.replace("_deg", "")]

        case(Api("wrong-type" if _value_name != "empty" else "empty", "CausticConeProfile.load_json",
                 f"{_key} {_value_name}", _profile_array))


def _huge_integer_profile(tmp):
    from caustic_cones.core.profile import CausticConeProfile

    path = tmp / "profile.json"
    path.write_bytes(_json_text(_set(good_profile_dict(), ["apex_offset"], "@@HUGE@@")))
    return (lambda: CausticConeProfile.load_json(path)), [str(path), "digits"]


case(Api("absurd-size", "CausticConeProfile.load_json", "apex_offset of 5001 digits", _huge_integer_profile))


# a fitted profile's provenance, as `floor-map --profiles` reads it: every number prediction uses
FIT = os.path.join(inputs.ROOT, "captures", "fits", "round-medium.json")     # a fit with every key: warp too


def _fit_provenance():
    with open(FIT, encoding="utf-8") as stream:
        return json.load(stream)


_SCALAR_VALUES = ("NaN", "inf", "1e300", "-1e300", "a string", "a list", "an object", "true", "401 digits")
_ELEMENT_VALUES = ("NaN", "inf", "1e300", "a string", "a list", "an object")
FIT_DAMAGE = []       # (kind, name, path of keys, value, fragment the message names)
for _path, _bad in ((("heights_m",), ("-1", "11")), (("apex_depth", "theta_deg"), ("-1", "200")),
                    (("apex_depth", "offset_m"), ()), (("apex_depth", "skew_m"), ("1e3",)),
                    (("ray_optics", "correction", "theta_deg"), ("-1", "200")),
                    (("ray_optics", "correction", "factor"), ("-1",))):
    key = "provenance." + ".".join(_path)
    for _value_name in ("a string", "an object", "a number"):
        FIT_DAMAGE.append(("wrong-type", f"{key} {_value_name}", _path,
                           {"a string": "12", "an object": {"a": 1}, "a number": 3.0}[_value_name], key))
    _cell = (1, 0) if _path[-1] in ("offset_m", "skew_m") else (1,)
    for _value_name in _ELEMENT_VALUES + _bad:
        _value = BAD_VALUES[_value_name][1] if _value_name in BAD_VALUES else float(_value_name)
        FIT_DAMAGE.append((BAD_VALUES.get(_value_name, ("out-of-range",))[0], f"{key}[1] {_value_name}",
                           _path + _cell, _value, key))
    if _path != ("heights_m",):         # any number of heights is a list of heights
        FIT_DAMAGE.append(("corrupt", f"{key} one short", _path, "SHORTER", key.rsplit(".", 1)[0]))
for _path in (("apex_depth",), ("ray_optics",), ("ray_optics", "correction"), ("ray_optics", "warp")):
    for _value_name, _value in (("a string", "fitted"), ("a list", [1, 2]), ("a number", 3.0), ("true", True)):
        FIT_DAMAGE.append(("wrong-type", f"provenance.{'.'.join(_path)} {_value_name}", _path, _value,
                           "provenance." + ".".join(_path)))
for _key, _extra in (("shift_m", ("2",)), ("spread", ("0", "-1", "1e3"))):
    for _value_name in _SCALAR_VALUES + _extra:
        _value = BAD_VALUES[_value_name][1] if _value_name in BAD_VALUES else float(_value_name)
        FIT_DAMAGE.append((BAD_VALUES.get(_value_name, ("out-of-range",))[0],
                           f"provenance.ray_optics.warp.{_key} {_value_name}", ("ray_optics", "warp", _key), _value,
                           f"provenance.ray_optics.warp.{_key}"))


def _damaged_fit(path_of_keys, value):
    data = _fit_provenance()
    node = data["provenance"]
    for part in path_of_keys[:-1]:
        node = node[part]
    if value == "SHORTER":
        node[path_of_keys[-1]] = node[path_of_keys[-1]][:-1]
    else:
        node[path_of_keys[-1]] = value
    return _json_text(data)


for _kind, _name, _path, _value, _fragment in FIT_DAMAGE:
    def _fit_case(tmp, path=_path, value=_value, fragment=_fragment):
        folder = Path(inputs.profile_folder(str(tmp / "profiles")))
        bad = folder / "round-0.5.json"          # the fit of round at fill 0.5 beside the synthetic ones
        bad.write_bytes(_damaged_fit(path, value))
        return (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8",
                 "--profiles", folder, "--out", tmp / "map.exr"], [str(bad), fragment])

    case(Cli(_kind, "floor-map --profiles (a fit's provenance)", _name, _fit_case, needs=FIT))


def _two_fits_of_one_fill(tmp):
    folder = Path(inputs.profile_folder(str(tmp / "profiles")))
    (folder / "round-high-again.json").write_bytes((folder / "round-0.9.json").read_bytes())
    return (["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8",
             "--profiles", folder, "--out", tmp / "map.exr"],
            [str(folder / "round-0.9.json"), str(folder / "round-high-again.json"), "both fits of 'round'"])


case(Cli("corrupt", "floor-map --profiles", "two fits of one fixture and fill", _two_fits_of_one_fill))


# the apparatus description: every number it holds
def _apparatus_data():
    import tomllib

    from caustic_cones.core.apparatus import DEFAULT_PATH

    with open(DEFAULT_PATH, "rb") as stream:
        return tomllib.load(stream)


def _numeric_leaves(node, path=()):
    """Paths (keys and indices) of every number in a parsed TOML (lists of numbers included)."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _numeric_leaves(value, path + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _numeric_leaves(value, path + (index,))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path


APPARATUS_LEAVES = list(_numeric_leaves(_apparatus_data()))
for _path in APPARATUS_LEAVES:
    for _value_name in ("NaN", "inf", "-inf", "1e300", "-1", "a string", "a list", "true", "401 digits"):
        def _apparatus_number(tmp, path=_path, value=BAD_VALUES[_value_name][1]):
            from caustic_cones.core.apparatus import load_apparatus

            file = tmp / "apparatus.toml"
            file.write_bytes(_toml_text(_set(_apparatus_data(), list(path), value)))
            fragment = _dotted(path if isinstance(path[-1], str) else path[:-1])
            return (lambda: load_apparatus(file)), [str(file), fragment]

        case(Api(BAD_VALUES[_value_name][0], "load_apparatus (every number)", f"{_dotted(_path)} {_value_name}",
                 _apparatus_number))


def _apparatus_text_case(text_of, fragment):
    def build(tmp):
        from caustic_cones.core.apparatus import load_apparatus

        file = tmp / "apparatus.toml"
        file.write_bytes(text_of())
        return (lambda: load_apparatus(file)), [str(file), fragment]
    return build


for _kind, _name, _text_of, _fragment in [
        ("absurd-size", "glass_ior of 5001 digits",
         lambda: _toml_text(_set(_apparatus_data(), ["materials", "glass_ior"], "@@HUGE@@")), "digits"),
        ("absurd-size", "an array nested 5000 deep", lambda: apparatus_text().encode() + b"\nx = " + nested(5000).encode(),
         "nested too deeply"),
        ("absurd-size", "an inline table nested 5000 deep",
         lambda: apparatus_text().encode() + b"\nx = " + b"{a = " * 5000 + b"1" + b"}" * 5000, "nested too deeply"),
        ("corrupt", "[fixtures.round] with its own outer and inner",
         lambda: _toml_text(_set(_set(_apparatus_data(), ["fixtures", "round", "outer"], [[0, 0], [0.05, 0.1]]),
                                 ["fixtures", "round", "inner"], [[0, 0.004], [0.045, 0.1]])), "both a drawing"),
        ("corrupt", "outer = 5 in a shorthand fixture",
         lambda: _toml_text(_set(_apparatus_data(), ["fixtures", "flat", "outer"], 5)), "both a drawing"),
        ("corrupt", "an unknown key in a shorthand fixture",
         lambda: _toml_text(_set(_apparatus_data(), ["fixtures", "cone", "colour"], "amber")), "unknown key 'colour'"),
        ("out-of-range", "glass_ior 1e300 (a black map)",
         lambda: _toml_text(_set(_apparatus_data(), ["materials", "glass_ior"], 1e300)), "materials.glass_ior"),
        ("out-of-range", "a fixture's glass_ior 5",
         lambda: _toml_text(_set(_apparatus_data(), ["fixtures", "round", "glass_ior"], 5.0)),
         "fixtures.round.glass_ior"),
        ("absurd-size", "floor_map.resolution 100000",
         lambda: _toml_text(_set(_apparatus_data(), ["floor_map", "resolution"], 100000)), "floor_map.resolution"),
        ("wrong-type", "floor_map.resolution 256.5",
         lambda: _toml_text(_set(_apparatus_data(), ["floor_map", "resolution"], 256.5)), "floor_map.resolution"),
        ("absurd-size", "a marker id of 401 digits",
         lambda: _toml_text(_set(_apparatus_data(), ["photo_rig", "markers", "ids", 0], "@@BIG@@")),
         "photo_rig.markers.ids")]:
    case(Api(_kind, "load_apparatus", _name, _apparatus_text_case(_text_of, _fragment)))


# a drawn vessel's points
def _drawn_vessel(outer=None, inner=None):
    data = _apparatus_data()
    data["fixtures"]["drawn"] = {"outer": outer or [[0, 0], [0.04, 0], [0.045, 0.06], [0.03, 0.1]],
                                 "inner": inner or [[0, 0.004], [0.037, 0.004], [0.041, 0.06], [0.027, 0.1]]}
    return data


for _side in ("outer", "inner"):
    for _value_name in ("NaN", "inf", "1e300", "a string", "a list", "an object", "true", "401 digits"):
        def _drawn_point(tmp, side=_side, value=BAD_VALUES[_value_name][1]):
            from caustic_cones.core.apparatus import load_apparatus

            data = _drawn_vessel()
            data["fixtures"]["drawn"][side][2][1] = value
            file = tmp / "apparatus.toml"
            file.write_bytes(_toml_text(data))
            return (lambda: load_apparatus(file)), [str(file), f"fixtures.drawn.{side}[2]"]

        case(Api(BAD_VALUES[_value_name][0], "load_apparatus (a drawn vessel)", f"{_side}[2] z {_value_name}",
                 _drawn_point))
    for _name, _points, _fragment in (("a point of 3 numbers", [[0, 0], [0.04, 0, 1], [0.04, 0.1]], f"{_side}[1]"),
                                      ("a bare number", [[0, 0], 0.04, [0.04, 0.1]], f"{_side}[1]"),
                                      ("one point", [[0, 0]], _side),
                                      ("20001 points", [[0, 0]] + [[0.04, k * 1e-5] for k in range(20000)], _side)):
        def _drawn_list(tmp, side=_side, points=_points, fragment=_fragment):
            from caustic_cones.core.apparatus import load_apparatus

            data = _drawn_vessel()
            data["fixtures"]["drawn"][side] = points
            file = tmp / "apparatus.toml"
            file.write_bytes(_toml_text(data))
            return (lambda: load_apparatus(file)), [str(file), f"fixtures.drawn.{fragment}"]

        case(Api("absurd-size" if "20001" in _name else "wrong-type", "load_apparatus (a drawn vessel)",
                 f"{_side} {_name}", _drawn_list))


def _ten_thousand_point_vessel(tmp):
    def check():
        import time

        from caustic_cones.core.apparatus import load_apparatus

        t = np.linspace(0, 1, 10000)
        outer = np.c_[np.r_[0.0, 0.03 + 0.002 * np.sin(20 * t[1:])], 0.1 * t]
        inner = np.c_[np.r_[0.0, outer[1:, 0] - 0.005], 0.004 + 0.096 * t]
        file = tmp / "apparatus.toml"
        file.write_bytes(_toml_text(_drawn_vessel(outer.tolist(), inner.tolist())))
        start = time.perf_counter()
        apparatus = load_apparatus(file)
        assert time.perf_counter() - start < 30          # the O(n^2) check took hours at 10 000 points
        assert "drawn" in apparatus.fixtures
    return check


case(Answers("odd-but-valid", "load_apparatus (a drawn vessel)", "10 000 points per wall: checked and kept",
             _ten_thousand_point_vessel))


def _drawn_round_is_described(tmp):
    """A --apparatus drawing the photographed fixture otherwise: the map is that description's, and says so."""
    def check():
        import contextlib
        import io

        from caustic_cones.cli import main

        data = _drawn_vessel()
        data["fixtures"]["round"] = data["fixtures"].pop("drawn")
        (tmp / "mine").mkdir()
        file = tmp / "mine" / "apparatus.toml"      # not beside the fits (that would be the one they were made of)
        file.write_bytes(_toml_text(data))
        folder = inputs.profile_folder(str(tmp / "profiles"))
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "16",
                         "--apparatus", str(file), "--profiles", folder, "--out", str(tmp / "map.exr")]) == 0
        assert json.loads(out.getvalue().strip().splitlines()[-1])["source"] == "description"
    return check


case(Answers("odd-but-valid", "floor-map --apparatus", "the photographed round drawn otherwise: answered by the "
             "drawing (source description)", _drawn_round_is_described))


# the flicker analysis: its numbers
for _path, _values in ((("fps",), ("NaN", "inf", "1e300", "-1", "a string", "a list", "true", "401 digits")),
                       (("frames_without_flame",), ("-1", "a string", "a list", "true", "401 digits")),
                       (("series", "brightness", 3), ("NaN", "inf", "1e300", "a string", "a list", "401 digits")),
                       (("series", "height_px", 3), ("NaN", "1e300", "a string", "401 digits")),
                       (("series", "lean_px"), ("a string", "an object", "true"))):
    for _value_name in _values:
        def _analysis_number(tmp, path=_path, value=BAD_VALUES[_value_name][1]):
            file = tmp / "analysis.json"
            file.write_bytes(_json_text(_set(analysis_dict(), list(path), value)))
            name = ".".join(p for p in path if isinstance(p, str))
            return (["flicker", "synthesize", file, "--out", tmp / "series.json"], [str(file), name])

        case(Cli(BAD_VALUES[_value_name][0], "flicker synthesize (the analysis' numbers)",
                 f"{_dotted(_path)} {_value_name}", _analysis_number))


def _read_of_dev_zero(argv_of, fragment):
    def build(tmp):
        if not os.path.exists("/dev/zero"):
            import pytest

            pytest.skip("no /dev/zero")
        return argv_of(tmp), ["/dev/zero", fragment]
    return build


case(Cli("absurd-size", "flicker synthesize", "the analysis is /dev/zero",
         _read_of_dev_zero(lambda tmp: ["flicker", "synthesize", "/dev/zero", "--out", tmp / "s.json"], "larger than")))
case(Cli("absurd-size", "bench --profile", "the profile is /dev/zero",
         _read_of_dev_zero(lambda tmp: ["bench", "--quick", "--profile", "/dev/zero", "--out", tmp / "b"], "larger than"),
         needs=BENCH_TRUTH))
case(Cli("absurd-size", "floor-map --apparatus", "the apparatus is /dev/zero",
         _read_of_dev_zero(lambda tmp: ["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3",
                                        "--apparatus", "/dev/zero", "--out", tmp / "m.exr"], "larger than")))


def _reader_of_dev_zero(read):
    def build(tmp):
        if not os.path.exists("/dev/zero"):
            import pytest

            pytest.skip("no /dev/zero")
        return (lambda: read("/dev/zero")), ["/dev/zero", "larger than"]
    return build


for _name, _read in (("read_ies", lambda path: importlib.import_module("caustic_cones.core.ies").read_ies(path)),
                     ("core.images.read_image",
                      lambda path: importlib.import_module("caustic_cones.core.images").read_image(path)),
                     ("load_apparatus", lambda path: importlib.import_module("caustic_cones.core.apparatus")
                      .load_apparatus(path)),
                     ("CausticConeProfile.load_json", lambda path: importlib.import_module("caustic_cones.core.profile")
                      .CausticConeProfile.load_json(path))):
    case(Api("absurd-size", _name, "the file is /dev/zero (no size to stat: the read itself is bounded)",
             _reader_of_dev_zero(_read)))


# every bounded size and every number of the verbs' flags, at and past its bounds
_FLAG_CASES = [
    ("floor-map", "--extent", ["1e300", "1001", "-1e300"]),
    ("floor-map", "--height", ["-inf", "10.5", "1e300"]),
    ("floor-map", "--fill", ["-inf", "1e300"]),
    ("floor-map", "--tilt", ["89.5", "-90", "1e300"]),
    ("floor-map", "--res", ["4097", "99999999999999999999", "-1"]),
    ("floor-map", "--samples", ["65537", "-1", "99999999999999999999"]),
    ("flicker synthesize", "--count", ["-1", "8193", "1000000000"]),
    ("flicker synthesize", "--frames", ["-1", "33554433", "99999999999999999999"]),
    ("flicker synthesize", "--seed", ["-1", "4294967296", "99999999999999999999"]),
    ("rig", "--seed", ["-1", "42949", "100000000000000000000000"]),
    ("rig", "--budget", ["nan", "inf", "0", "-1"]),
]
for _verb, _flag, _values in _FLAG_CASES:
    for _value in _values:
        def _flag_case(tmp, verb=_verb, flag=_flag, value=_value):
            if verb == "floor-map":
                argv = ["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", "8",
                        "--out", tmp / "map.exr"]
            elif verb == "rig":
                argv = ["rig", "--config", "round-high-fifteen_inch", "--out", tmp / "captures"]
            else:
                file = tmp / "analysis.json"
                file.write_text(json.dumps(analysis_dict()))
                argv = ["flicker", "synthesize", file, "--out", tmp / "series.npz"]
            return [*argv, f"{flag}={value}"], [flag]

        _kind = ("non-finite" if _value.lstrip("-") in ("inf", "nan") else
                 "absurd-size" if len(_value.lstrip("-")) > 8 or "e300" in _value else "out-of-range")
        case(Cli(_kind, _verb, f"{_flag} {_value}", _flag_case))


# --- the Blender verbs ------------------------------------------------------------------------------------------

for _kind, _args, _fragment in [
        ("non-finite", ["--qibla-azimuth", "nan"], "qibla_azimuth_deg"),
        ("non-finite", ["--qibla-azimuth", "inf"], "qibla_azimuth_deg"),
        ("non-finite", ["--roof-height", "nan"], "roof_height"),
        ("out-of-range", ["--roof-height", "20"], "roof_height"),
        ("out-of-range", ["--bays", "0"], "bays"),
        ("out-of-range", ["--first-bay", "-1"], "bays"),
        ("out-of-range", ["--total-bays", "0"], "total_bays"),
        ("wrong-type", ["--naves", "7-2"], "naves"),
        ("wrong-type", ["--naves", "a-b"], "naves"),
        ("wrong-type", ["--section", "nowhere"], "section"),
        ("wrong-type", ["--out", "hall.txt"], "--out"),
        ("absurd-size", ["--total-bays", "200000"], "total_bays"),
        ("absurd-size", ["--total-bays", "200000", "--bays", "200000"], "total_bays")]:
    def _mosque(tmp, args=_args, fragment=_fragment):
        args = [str(tmp / a) if a.endswith(".txt") else a for a in args]
        out = [] if "--out" in args else ["--out", tmp / "hall.blend"]
        return ["mosque", *out, *args], [fragment]

    case(Cli(_kind, "mosque", " ".join(_args), _mosque, needs="bpy"))


def _wide_vessel_file(tmp, radius):
    """The period lamps' file with one more drawn vessel, a straight jar ``radius`` m wide."""
    text = Path(inputs.ROOT, "caustic_cones", "data", "period_lamps.toml").read_text(encoding="utf-8")
    text += (f"\n[fixtures.vat]\nouter = [[0.0, 0.0], [{radius}, 0.0], [{radius}, 0.2]]\n"
             f"inner = [[0.0, 0.004], [{radius - 0.003}, 0.004], [{radius - 0.003}, 0.2]]\n")
    path = tmp / "wide.toml"
    path.write_text(text, encoding="utf-8")
    return path


for _kind, _name, _args, _radius, _fragment in [
        ("wrong-type", "--jar-fixture amphora (not a study vessel, no --apparatus)",
         ["--jar-lamps", "--jar-fixture", "amphora"], None, "--apparatus"),
        ("missing", "--apparatus PERIOD --jar-fixture amphora (not in the file)",
         ["--jar-lamps", "--jar-fixture", "amphora"], 0.05, "no fixture 'amphora'"),
        ("absurd-size", "--apparatus with a 60 cm jar, --lamp-spacing 0.5 (too wide for a bay)",
         ["--jar-lamps", "--jar-fixture", "vat", "--lamp-spacing", "0.5"], 0.3, "too wide for a bay"),
        ("absurd-size", "--apparatus with an 18 cm cup (too wide for the tray's holes)",
         ["--polycandela", "--poly-fixture", "vat"], 0.09, "too wide for the tray's holes")]:
    def _drawn_fixture(tmp, args=_args, radius=_radius, fragment=_fragment):
        given = [] if radius is None else ["--apparatus", _wide_vessel_file(tmp, radius)]
        return ["mosque", "--out", tmp / "hall.blend", "--section", "test", *given, *args], [fragment]

    case(Cli(_kind, "mosque", _name, _drawn_fixture, needs="bpy"))


def _blend_bytes(kind):
    def build(tmp):
        path = tmp / "scene.blend"
        content = {"a text file": b"not a blend file\n", "empty": b"", "binary": binary_bytes(),
                   "a zstd header then nothing": b"\x28\xb5\x2f\xfd" + bytes(64),
                   "an uncompressed header then nothing": b"BLENDER-v405" + bytes(64)}[kind]
        path.write_bytes(content)
        return ["lux-map", path, "--out", tmp / "lux"], [str(path)]
    return build


for _kind, _name in [("corrupt", "a text file"), ("empty", "empty"), ("binary", "binary"),
                     ("truncated", "a zstd header then nothing"), ("truncated", "an uncompressed header then nothing")]:
    case(Cli(_kind, "lux-map", f"the .blend is {_name}", _blend_bytes(_name), needs="bpy"))


def _lux_args(args, fragment):
    def build(tmp):
        path = tmp / "scene.blend"
        path.write_bytes(b"BLENDER-v405" + bytes(64))     # never opened: the arguments are refused first
        return ["lux-map", path, "--out", tmp / "lux", *args], [fragment]
    return build


for _kind, _args, _fragment in [("missing", ["--plane-height", "0.8"], "no such"),
                                ("non-finite", ["--plane-height", "nan"], "--plane-height"),
                                ("out-of-range", ["--plane-height", "-1"], "--plane-height"),
                                ("non-finite", ["--pixel-size", "inf"], "--pixel-size"),
                                ("out-of-range", ["--pixel-size", "0"], "--pixel-size"),
                                ("out-of-range", ["--samples", "0"], "--samples"),
                                ("out-of-range", ["--bounces", "-1"], "--bounces")]:
    if _kind == "missing":
        def _missing_blend(tmp, fragment=_fragment):
            return ["lux-map", tmp / "absent.blend", "--out", tmp / "lux"], [str(tmp / "absent.blend"), fragment]
        case(Cli(_kind, "lux-map", "no such .blend", _missing_blend, needs="bpy"))
    else:
        case(Cli(_kind, "lux-map", " ".join(_args), _lux_args(_args, _fragment), needs="bpy"))


# --- sweep: the study file and the cluster (refused before anything is rendered or written) ----------------------

SWEEP_STUDY = """[hall]
section = "test"
[render]
samples = 4
pixel_size = 0.5
[axes]
"""


def _free_port():
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


for _kind, _name, _axes, _extra, _fragment in [
        ("wrong-type", "an unknown axis", "moon = [1, 2]", [], "unknown axis 'moon'"),
        ("empty", "an empty axis", "jar_fill = []", [], "axis 'jar_fill' is empty"),
        ("out-of-range", "a fill the hall cannot hang", "jar_fill = [0.5, 1.5]", [], "jar_fill must be a finite number in [0, 1]"),
        ("out-of-range", "a hanging height above the arches", "jar_height = [3.0, 9.0]", [],
         "jar_height must be a finite number in [2, 4]"),
        ("missing", "a scheduler that does not answer", "jar_fill = [0.5]", ["--scheduler"],
         "does not answer in 10 s")]:
    def _sweep(tmp, axes=_axes, extra=_extra, fragment=_fragment):
        study = tmp / "study.toml"
        study.write_text(SWEEP_STUDY + axes + "\n")
        if extra:
            extra = [*extra, f"tcp://127.0.0.1:{_free_port()}"]      # nothing listens there
        return ["sweep", study, "--out", tmp / "out", *extra], [str(study), fragment]

    case(Cli(_kind, "sweep", _name, _sweep))


def _sweep_missing(tmp):
    return ["sweep", tmp / "absent.toml", "--out", tmp / "out"], [str(tmp / "absent.toml"), "no such file"]


case(Cli("missing", "sweep", "no such study file", _sweep_missing))


def _sweep_into_its_study(tmp):
    study = tmp / "study.toml"
    study.write_text(SWEEP_STUDY + "jar_fill = [0.5]\n")
    return ["sweep", study, "--out", tmp], [str(tmp), "holds the input study"]


case(Cli("wrong-type", "sweep", "--out holds the study file", _sweep_into_its_study))


def _sweep_binary(tmp):
    study = tmp / "study.toml"
    study.write_bytes(binary_bytes())
    return ["sweep", study, "--out", tmp / "out"], [str(study), "not a UTF-8 text file"]


case(Cli("binary", "sweep", "the study file is binary", _sweep_binary))


def _compare_args(args, fragment):
    def build(tmp):
        return ["compare", "--section", "test", "--out", tmp / "compare", *args], [fragment]
    return build


for _kind, _args, _fragment in [("absurd-size", ["--draws", "100000000"], "--draws"),
                                ("out-of-range", ["--draws", "19"], "--draws"),
                                ("absurd-size", ["--samples", "99999999"], "--samples"),
                                ("out-of-range", ["--samples", "1"], "--samples"),
                                ("absurd-size", ["--bounces", "2000"], "--bounces"),
                                ("non-finite", ["--pixel-size=nan"], "--pixel-size"),
                                ("absurd-size", ["--pixel-size", "0.001"], "--pixel-size"),
                                ("absurd-size", ["--section", "full", "--pixel-size", "0.005"], "more than 16777216 pixels"),
                                ("wrong-type", ["--flame-range", "13,5"], "--flame-range")]:
    case(Cli(_kind, "compare", " ".join(_args), _compare_args(_args, _fragment), needs="bpy"))


# --- scenes/render.py, the farm script ---------------------------------------------------------------------------

SCRIPT_CASES = []


def small_scene(path):
    """A .blend with the factory cube, camera and light, 32 x 24 px, 1 Cycles sample, frames 1-3 (needs bpy)."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=False)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 32, 24
    scene.cycles.samples, scene.frame_end = 1, 3
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return path


def _script_args(args, fragment, blend="placeholder"):
    """A row whose arguments are refused before the .blend is opened (a placeholder that only looks like one), or
    (``blend="scene"``) once a real small scene is open."""
    def build(tmp):
        path = tmp / "scene.blend"
        if blend == "scene":
            small_scene(path)
        else:
            path.write_bytes(b"BLENDER-v500" + bytes(64))
        argv = [str(tmp / a[1:]) if a.startswith("@") else a for a in args]
        out = [] if "--out" in argv else ["--out", str(tmp / "frames")]
        return [str(path), *out, *argv], [fragment.replace("@", str(tmp) + "/")]
    return build


for _kind, _args, _fragment in [
        ("out-of-range", ["--samples", "2097153"], "--samples: 2097153 is outside the allowed range 1..1048576"),
        ("out-of-range", ["--samples", "0"], "allowed range 1..1048576"),
        ("absurd-size", ["--samples", "9" * 5000], "--samples"),
        ("wrong-type", ["--samples", "1.5"], "--samples"),
        ("out-of-range", ["--threads", "99999999999"], "--threads: 99999999999 is outside the allowed range 0..1024"),
        ("out-of-range", ["--threads", "-1"], "--threads"),
        ("absurd-size", ["--frames", "1-999999999999"], "outside Blender's range -1048574..1048574"),
        ("absurd-size", ["--frames", "1-20000"], "at most 10000"),
        ("absurd-size", ["--frames", ",".join(["1-9000"] * 3)], "at most 10000"),
        ("absurd-size", ["--frames", "9" * 5000], "--frames"),
        ("wrong-type", ["--frames", "9-2"], "ends before it starts"),
        ("wrong-type", ["--frames", "a"], "--frames"),
        ("wrong-type", ["--frames", "1,,2"], "--frames"),
        ("out-of-range", ["--percent", "0"], "--percent"),
        ("out-of-range", ["--percent", "101"], "--percent"),
        ("out-of-range", ["--resolution", "0x10"], "--resolution"),
        ("out-of-range", ["--resolution", "20000x10"], "--resolution"),
        ("absurd-size", ["--resolution", "9" * 5000 + "x2"], "--resolution"),
        ("wrong-type", ["--resolution", "12"], "--resolution"),
        ("out-of-range", ["--display-white", "0"], "--display-white"),
        ("non-finite", ["--display-white", "nan"], "--display-white"),
        ("non-finite", ["--display-white", "inf"], "--display-white"),
        ("wrong-type", ["--engine", "foo"], "--engine"),
        ("wrong-type", ["--format", "tiff"], "--format"),
        ("corrupt", ["--prefix", "../../escaped"], "--prefix: '../../escaped' is not a plain file name"),
        ("corrupt", ["--prefix", "/tmp/absolute"], "--prefix"),
        ("corrupt", ["--prefix", "sub/name"], "--prefix"),
        ("corrupt", ["--prefix", "back\\slash"], "--prefix"),
        ("corrupt", ["--prefix", ".."], "--prefix"),
        ("empty", ["--prefix", ""], "--prefix"),
        ("absurd-size", ["--prefix", "p" * 300], "--prefix: longer than 200 bytes"),
        ("wrong-type", ["--out", "@scene.blend"], "--out: '@scene.blend' exists and is not a folder"),
        ("out-of-range", ["--out", "/proc/caustic-cones-render"], "--out: cannot make the folder"),
        ("wrong-type", ["--out", "/dev/null/frames"], "--out: cannot make the folder"),
        ("out-of-range", ["--out", "/proc/self"], "--out: cannot write in '/proc/self'")]:
    SCRIPT_CASES.append(Script(_kind, "scenes/render.py", " ".join(a[:24] for a in _args), _script_args(_args, _fragment)))

for _kind, _args, _fragment in [("missing", ["--camera", "nobody"], "--camera: no camera object named 'nobody'"),
                                ("wrong-type", ["--camera", "Cube"], "--camera: no camera object named 'Cube'")]:
    SCRIPT_CASES.append(Script(_kind, "scenes/render.py", " ".join(_args), _script_args(_args, _fragment, "scene"),
                               needs="bpy"))


def _script_blend(kind):
    def build(tmp):
        path = tmp / "scene.blend"
        if kind == "missing":
            return [str(path), "--out", str(tmp / "frames")], [f"no such .blend file '{path}'"]
        if kind == "a folder":
            path.mkdir()
            return [str(path), "--out", str(tmp / "frames")], ["is a folder"]
        if kind == "not a .blend name":
            path = tmp / "scene.txt"
            path.write_bytes(b"BLENDER-v500")
            return [str(path), "--out", str(tmp / "frames")], ["not a .blend file name"]
        if kind == "truncated":
            data = small_scene(path).read_bytes()
            path.write_bytes(data[:len(data) // 3])
            return [str(path), "--out", str(tmp / "frames")], ["Blender cannot open", str(path)]
        path.write_bytes({"empty": b"", "binary": binary_bytes(), "a text file": b"frames, please\n"}[kind])
        return [str(path), "--out", str(tmp / "frames")], [str(path)]
    return build


for _kind, _name in [("empty", "empty"), ("binary", "binary"), ("corrupt", "a text file"), ("missing", "missing"),
                     ("wrong-type", "a folder"), ("wrong-type", "not a .blend name"), ("truncated", "truncated")]:
    SCRIPT_CASES.append(Script(_kind, "scenes/render.py", f"the .blend is {_name}", _script_blend(_name),
                               needs="bpy" if _name == "truncated" else ""))


# --- outputs: never an input, never a file the run did not write, never two runs at once -----------------------
# (each row: exit 2, one line naming the path and the cause, the folder exactly as before)

def _floor_map_argv(tmp, out, *extra, res=8):
    return ["floor-map", "--fixture", "round", "--fill", "0.5", "--height", "0.3", "--res", res, "--engine", "model",
            *extra, "--out", out]


def _synthesis_file(tmp, name="analysis.json"):
    path = tmp / name
    path.write_text(json.dumps(analysis_dict()))
    return path


def _a_user_folder(tmp, name="out"):
    folder = tmp / name
    folder.mkdir()
    (folder / "notes.txt").write_text("a user's notes, not an output of the tool\n")
    return folder


def _fake_blend(path):
    path.write_bytes(b"BLENDER-v405" + bytes(64))     # never opened: the outputs are refused first
    return path


def _output_is_input_video(tmp):
    video = tmp / "v.mp4"
    video.write_bytes(b"a flame video")
    return ["flicker", "analyze", video, "--out", video], ["--out", str(video), "is the input video"]


def _output_is_input_hard_link(tmp):
    video = tmp / "v.mp4"
    video.write_bytes(b"a flame video")
    os.link(video, tmp / "same.json")
    return ["flicker", "analyze", video, "--out", tmp / "same.json"], [str(tmp / "same.json"), "is the input"]


def _output_inside_the_frames(tmp):
    folder = Path(inputs.flame_frames(str(tmp / "frames")))
    return (["flicker", "analyze", folder, "--fps", "30", "--out", folder / "analysis.json"],
            [str(folder / "analysis.json"), "is inside the input folder video"])


def _output_is_input_analysis(tmp):
    path = _synthesis_file(tmp)
    return ["flicker", "synthesize", path, "--out", path], [str(path), "is the input analysis"]


def _model_out_is_input(tmp):
    path = _synthesis_file(tmp)
    return (["flicker", "synthesize", path, "--out", tmp / "s.json", "--model-out", tmp / "." / "analysis.json"],
            ["--model-out", "is the input analysis"])


def _two_outputs_one_file(tmp):
    path = _synthesis_file(tmp)
    return (["flicker", "synthesize", path, "--out", tmp / "x.json", "--model-out", tmp / "x.json"],
            ["--model-out", str(tmp / "x.json"), "is also --out"])


def _apparatus_is_out(tmp):
    path = tmp / "a.exr"
    path.write_text(apparatus_text())
    return _floor_map_argv(tmp, path, "--apparatus", path), [str(path), "is the input --apparatus"]


def _apparatus_toml_is_out(tmp):
    path = tmp / "a.toml"
    path.write_text(apparatus_text())
    return _floor_map_argv(tmp, path, "--apparatus", path), [str(path), "must name an .exr file"]


def _floor_map_out_a_folder(tmp):
    (tmp / "map.exr").mkdir()
    return _floor_map_argv(tmp, tmp / "map.exr"), [str(tmp / "map.exr"), "it is a folder"]


def _floor_map_out_dot(tmp):
    return _floor_map_argv(tmp, tmp / "."), [".exr"]


def _floor_map_out_under_a_file(tmp):
    (tmp / "plain").write_text("a file")
    return _floor_map_argv(tmp, tmp / "plain" / "map.exr"), [str(tmp / "plain"), "is a file, not a folder"]


def _floor_map_out_in_proc(tmp):
    return _floor_map_argv(tmp, "/proc/caustic-cones-map.exr"), ["cannot write into /proc: "]


def _synthesis_out_a_folder(tmp):
    path = _synthesis_file(tmp)
    (tmp / "series.json").mkdir()
    return ["flicker", "synthesize", path, "--out", tmp / "series.json"], [str(tmp / "series.json"), "it is a folder"]


def _compare_out_holds_the_blend(tmp):
    blend = _fake_blend(tmp / "hall.blend")
    return (["compare", "--blend", blend, "--out", tmp, "--b", "jar_fill=0"],
            ["--out", str(tmp), "holds the input --blend", str(blend)])


def _compare_out_a_user_folder(tmp):
    folder = _a_user_folder(tmp)
    return (["compare", "--section", "test", "--out", folder, "--b", "jar_fill=0"],
            [f"will not replace the folder {folder}", "notes.txt"])


def _compare_out_the_blend(tmp):
    blend = _fake_blend(tmp / "hall.blend")
    return (["compare", "--blend", blend, "--out", blend, "--b", "jar_fill=0"], [str(blend), "is a file"])


def _lux_map_exr_a_folder(tmp):
    blend = _fake_blend(tmp / "scene.blend")
    (tmp / "lux").mkdir()
    (tmp / "lux" / "x.exr").mkdir()
    (tmp / "lux" / "x.png").write_text("a previous map")
    return ["lux-map", blend, "--out", tmp / "lux" / "x"], [str(tmp / "lux" / "x.exr"), "it is a folder"]


def _lux_map_csv_is_the_blend(tmp):
    blend = _fake_blend(tmp / "x_bays.csv.blend")
    os.link(blend, tmp / "x_bays.csv")
    return ["lux-map", blend, "--out", tmp / "x"], [str(tmp / "x_bays.csv"), "is the input blend"]


def _lux_map_empty_out(tmp):
    blend = _fake_blend(tmp / "scene.blend")
    return ["lux-map", blend, "--out", ""], ["the output path is empty"]


def _rig_capture_a_user_folder(tmp):
    out = tmp / "captures"
    _a_user_folder(out.parent, "captures")
    folder = _a_user_folder(out, "round-high-fifteen_inch")
    return (["rig", "--config", "round-high-fifteen_inch", "--out", out],
            [f"will not replace the folder {folder}", "notes.txt, which this tool did not write"])


def _rig_capture_is_the_apparatus(tmp):
    out = tmp / "captures"
    out.mkdir()
    path = out / "round-high-fifteen_inch"
    path.write_text(apparatus_text())
    return (["rig", "--config", "round-high-fifteen_inch", "--apparatus", path, "--out", out],
            [str(path), "is the input --apparatus"])


def _fit_out_is_captures(tmp):
    captures = tmp / "captures"
    captures.mkdir()
    return ["fit", "--captures", captures, "--out", captures], ["--out", "is the input --captures"]


def _fit_out_holds_captures(tmp):
    captures = tmp / "fits" / "captures"
    captures.mkdir(parents=True)
    return ["fit", "--captures", captures, "--out", tmp / "fits"], ["--out", "holds the input --captures"]


def _validate_out_is_fits(tmp):
    captures, fits = inputs.validation_inputs(str(tmp))
    return (["validate", "--captures", captures, "--fits", fits, "--out", fits, "--skip-hdr", "--references",
             tmp / "none"], ["--out", "is the input --fits"])


def _bench_out_holds_the_profile(tmp):
    path = tmp / "bench" / "profile.json"
    path.parent.mkdir()
    path.write_text(json.dumps(good_profile_dict()))
    return ["bench", "--quick", "--profile", path, "--out", tmp / "bench"], ["--out", "holds the input --profile"]


for _kind, _target, _name, _build in [
        ("output-is-input", "flicker analyze", "--out the video itself", _output_is_input_video),
        ("output-is-input", "flicker analyze", "--out a hard link to the video", _output_is_input_hard_link),
        ("output-is-input", "flicker analyze", "--out inside the folder of frames", _output_inside_the_frames),
        ("output-is-input", "flicker synthesize", "--out the analysis itself", _output_is_input_analysis),
        ("output-is-input", "flicker synthesize", "--model-out the analysis (another spelling)", _model_out_is_input),
        ("output-is-input", "flicker synthesize", "--out and --model-out one file", _two_outputs_one_file),
        ("output-is-input", "floor-map", "--out the --apparatus file (.exr name)", _apparatus_is_out),
        ("output-is-input", "floor-map", "--out the --apparatus file (.toml)", _apparatus_toml_is_out),
        ("output-is-input", "compare", "--out the folder holding --blend", _compare_out_holds_the_blend),
        ("output-is-input", "compare", "--out the --blend file", _compare_out_the_blend),
        ("output-is-input", "lux-map", "an output is the .blend under another name", _lux_map_csv_is_the_blend),
        ("output-is-input", "rig", "a capture folder is the --apparatus file", _rig_capture_is_the_apparatus),
        ("output-is-input", "fit", "--out the --captures folder", _fit_out_is_captures),
        ("output-is-input", "fit", "--out a folder holding --captures", _fit_out_holds_captures),
        ("output-is-input", "validate --fits", "--out the --fits folder", _validate_out_is_fits),
        ("output-is-input", "bench", "--out the folder holding --profile", _bench_out_holds_the_profile),
        ("output-in-the-way", "floor-map", "--out an existing folder named map.exr", _floor_map_out_a_folder),
        ("output-in-the-way", "floor-map", "--out . (a folder)", _floor_map_out_dot),
        ("output-in-the-way", "floor-map", "--out under a plain file", _floor_map_out_under_a_file),
        ("output-in-the-way", "floor-map", "--out in /proc (cannot be written into)", _floor_map_out_in_proc),
        ("output-in-the-way", "flicker synthesize", "--out an existing folder", _synthesis_out_a_folder),
        ("output-in-the-way", "compare", "--out a folder of the user's files", _compare_out_a_user_folder),
        ("output-in-the-way", "lux-map", "--out prefix whose .exr is a folder", _lux_map_exr_a_folder),
        ("output-in-the-way", "lux-map", "--out empty", _lux_map_empty_out),
        ("output-in-the-way", "rig", "a capture folder of the user's files", _rig_capture_a_user_folder)]:
    case(Cli(_kind, _target, _name, _build))


def _busy(argv_of, output_of):
    """The output's lock held by another live process: the run refuses in one line naming that process."""
    def build(tmp):
        def check():
            import subprocess

            from caustic_cones.cli import main

            argv, fragments = argv_of(tmp)
            target = output_of(tmp)
            holder = subprocess.Popen([sys.executable, "-c", "import sys, time\n"
                                       "from caustic_cones.core.atomic import locked\n"
                                       "with locked(sys.argv[1]):\n"
                                       "    print('held', flush=True)\n"
                                       "    time.sleep(60)\n", str(target)], stdout=subprocess.PIPE, text=True)
            try:
                assert holder.stdout.readline().strip() == "held"
                before = sorted(os.listdir(tmp))
                assert main([str(a) for a in argv]) == 2
                assert sorted(os.listdir(tmp)) == before
            finally:
                holder.kill()
                holder.wait()
            assert main([str(a) for a in argv]) == 0          # the kernel dropped the dead run's lock
        return check
    return build


def _floor_map_busy(tmp):
    return _floor_map_argv(tmp, tmp / "map.exr"), []


def _synthesis_busy(tmp):
    path = _synthesis_file(tmp)
    return ["flicker", "synthesize", path, "--frames", "64", "--out", tmp / "series.json"], []


case(Answers("output-busy", "floor-map", "--out being written by another run: refused, then written once it ends",
             _busy(_floor_map_busy, lambda tmp: tmp / "map.exr")))
case(Answers("output-busy", "flicker synthesize", "--model-out being written by another run: refused",
             _busy(lambda tmp: (["flicker", "synthesize", _synthesis_file(tmp), "--frames", "64", "--out",
                                 tmp / "s.json", "--model-out", tmp / "m.json"], []), lambda tmp: tmp / "m.json")))
case(Answers("output-busy", "flicker synthesize", "--out's folder being written by another run: refused",
             _busy(_synthesis_busy, lambda tmp: tmp / "series.json")))


def _file_size_limit(argv_of, limit=8192, cause="File too large"):
    """`ulimit -f`: the write fails with EFBIG (Errno 27), or Blender's save stops short; the verdict is one line
    naming the output (``output``: the file, or the folder whose file it names), the previous output kept."""
    def build(tmp):
        def check():
            import resource
            import subprocess

            from interrupting import tree

            argv, output = argv_of(tmp)
            previous = output / "README.md" if output.is_dir() else output
            previous.write_bytes(b"the previous output")
            before = tree(tmp)
            result = subprocess.run([sys.executable, "-m", "caustic_cones", *map(str, argv)], cwd=inputs.ROOT,
                                    capture_output=True, text=True, timeout=300,
                                    preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)))
            lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
            assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr[-1500:]
            assert len(lines) == 1 and result.stderr.strip().endswith(lines[0]), result.stderr[-1500:]
            assert lines[0].startswith(f"error: cannot write {output}") and cause in lines[0], lines[0]
            assert tree(tmp) == before, "an earlier output changed or a temporary file was left"
        return check
    return build


case(Answers("full-disk", "floor-map", "a map past `ulimit -f`: one line naming it, the previous map kept",
             _file_size_limit(lambda tmp: (_floor_map_argv(tmp, tmp / "map.exr", res=256), tmp / "map.exr"))))
case(Answers("full-disk", "flicker synthesize", "a series past `ulimit -f`: one line naming it, the previous kept",
             _file_size_limit(lambda tmp: (["flicker", "synthesize", _synthesis_file(tmp), "--frames", "4000",
                                            "--out", tmp / "series.json"], tmp / "series.json"))))


def _validate_past_the_limit(tmp):
    captures, fits = inputs.validation_inputs(str(tmp / "inputs"))
    (tmp / "report").mkdir()
    return (["validate", "--captures", captures, "--fits", fits, "--out", tmp / "report", "--skip-hdr",
             "--references", tmp / "none"], tmp / "report")


case(Answers("full-disk", "validate", "figures past `ulimit -f`: one line naming the figure, the report kept",
             _file_size_limit(_validate_past_the_limit, limit=65536), slow=True))
case(Answers("full-disk", "mosque", "a .blend past `ulimit -f` (Blender says saved): refused, the previous kept",
             _file_size_limit(lambda tmp: (["mosque", "--section", "test", "--out", tmp / "hall.blend"],
                                           tmp / "hall.blend"), limit=32768, cause="Blender's save stopped")))


# --- operators, properties and update callbacks (run by test_blender.py, in a factory-fresh file) ---------------

@dataclass(frozen=True)
class InBlender:
    """``build(bpy, tmp)`` sets the case up and returns (run, fragments, state): ``run()`` is the user's action;
    an operator must report ERROR and cancel (bpy.ops raises RuntimeError with the report), a property or
    update callback must leave its ``status`` saying why, ``run()`` returning that text. ``state()`` (or None)
    snapshots what must not change; the file's datablock counts must not change either."""
    kind: str
    target: str
    name: str
    build: Callable
    needs: str = ""


BLENDER_CASES = []


def _light_state(obj):
    settings = obj.data.caustic_cone
    return lambda: (settings.profile_json, settings.power, settings.source, settings.filepath,
                    settings.bundle_size, tuple(obj.children))


def _add(**settings):
    def build(bpy, tmp):
        def run():
            bpy.ops.object.caustic_cone_add(**settings)
        return run, [], None
    return build


OPERATOR_ARGUMENTS = [
    ("absurd-size", "power inf (the operator stores 3.4e38)", dict(power=math.inf), "at most"),
    ("non-finite", "power nan", dict(power=math.nan), "finite number > 0"),
    ("out-of-range", "power 0", dict(power=0.0), "flame power"),
    ("out-of-range", "power -1", dict(power=-1.0), "flame power"),
    ("absurd-size", "power 1e7", dict(power=1e7), "at most"),
    ("non-finite", "height nan", dict(height=math.nan), "height"),
    ("out-of-range", "height 0", dict(height=0.0), "height"),
    ("missing", "JSON source without a file", dict(source="JSON", filepath=""), "no file path"),
    ("non-finite", "lamp's custom fill nan", dict(source="PREDICTED", fill_preset="CUSTOM", fill=math.nan),
     "fill must be a finite number"),
]
for _kind, _name, _settings, _fragment in OPERATOR_ARGUMENTS:
    def _operator(bpy, tmp, settings=_settings, fragment=_fragment):
        run, _, _ = _add(**settings)(bpy, tmp)
        return run, [fragment], None

    BLENDER_CASES.append(InBlender(_kind, "Add > Light > Caustic Cone", _name, _operator))

BLENDER_PROFILE_CASES = ("truncated", "empty", "binary", "latin-1 text", "a JSON list", "provenance a list",
                         "intensity NaN", "intensities 1e300", "all intensities zero", "lengths differ",
                         "apex offset of 401 digits", "apex offset of 5001 digits")
for _name in BLENDER_PROFILE_CASES:
    def _operator_file(bpy, tmp, name=_name):
        path = _profile_file(tmp, name)
        run, _, _ = _add(source="JSON", filepath=str(path))(bpy, tmp)
        return run, [str(path), PROFILE_DAMAGE[name][2]], None

    BLENDER_CASES.append(InBlender(PROFILE_DAMAGE[_name][0], "Add > Light > Caustic Cone (JSON file)", _name,
                                   _operator_file))


def _good_lamp(bpy, tmp):
    good = tmp / "good.json"
    inputs.ring_profile().save_json(str(good))
    bpy.ops.object.caustic_cone_add(source="JSON", filepath=str(good), power=2.0)
    return bpy.context.view_layer.objects.active, good


for _name in ("truncated", "binary", "provenance a list", "intensities 1e300", "all intensities zero"):
    def _sync(bpy, tmp, name=_name):
        obj, good = _good_lamp(bpy, tmp)
        good.write_bytes(PROFILE_DAMAGE[name][1])       # the file changed on disk since the lamp was made

        def run():
            with bpy.context.temp_override(object=obj, active_object=obj, light=obj.data):
                bpy.ops.light.caustic_cone_sync()
        return run, [str(good), PROFILE_DAMAGE[name][2]], _light_state(obj)

    BLENDER_CASES.append(InBlender(PROFILE_DAMAGE[_name][0], "Rebuild Caustic Cone (sync operator)", _name, _sync))

    def _callback(bpy, tmp, name=_name):
        obj, _ = _good_lamp(bpy, tmp)
        bad = _profile_file(tmp, name)
        settings = obj.data.caustic_cone
        state = _light_state(obj)

        def run():
            settings.filepath = str(bad)                 # the update callback re-reads the profile
            return settings.status

        def unchanged_but_the_path():
            return state()[:3] + state()[4:]
        return run, [str(bad), PROFILE_DAMAGE[name][2]], unchanged_but_the_path

    BLENDER_CASES.append(InBlender(PROFILE_DAMAGE[_name][0], "profile file property (update callback)", _name,
                                   _callback))

for _kind, _value, _fragment in [("non-finite", math.nan, "finite number > 0"), ("non-finite", math.inf, "at most"),
                                 ("out-of-range", -1.0, "flame power"), ("out-of-range", 0.0, "flame power"),
                                 ("absurd-size", 1e7, "at most")]:
    def _power(bpy, tmp, value=_value, fragment=_fragment):
        bpy.ops.object.caustic_cone_add(power=2.0)
        obj = bpy.context.view_layer.objects.active
        settings = obj.data.caustic_cone

        def run():
            settings.power = value
            return settings.status
        return run, [fragment, "kept 2 W"], _light_state(obj)

    BLENDER_CASES.append(InBlender(_kind, "the light's power property", f"power = {_value:g}", _power))


# the settings an update callback checks: a NaN, inf or absurd entry set back (fill and height to the lamp's
# stored profile, colour and reach to their defaults), the profile and the bundle as they were
_SETTING_BACK = {"fill": "0.9", "height": "0.381", "flame_temperature": "1850", "eevee_cutoff_distance": "100"}
_SETTING_WORDS = {"fill": "fill", "height": "hanging height", "flame_temperature": "flame colour temperature",
                  "eevee_cutoff_distance": "EEVEE light reach"}
for _setting, _source in (("fill", "PREDICTED"), ("height", "PREDICTED"), ("fill", "BUILTIN"),
                          ("flame_temperature", "BUILTIN"), ("eevee_cutoff_distance", "BUILTIN")):
    # Blender clamps a number past a hard min or max itself (fill 1e300 is fill 1): only a NaN slips past those,
    # and past the soft-only ends (no max height or reach) inf and 1e300 too
    for _value in (math.nan,) + ((math.inf, 1e300) if _setting in ("height", "eevee_cutoff_distance") else ()):
        def _setting_case(bpy, tmp, setting=_setting, value=_value, source=_source):
            bpy.ops.object.caustic_cone_add(power=2.0)
            obj = bpy.context.view_layer.objects.active
            settings = obj.data.caustic_cone
            settings.source = source
            state = _light_state(obj)

            def run():
                setattr(settings, setting, value)
                assert f"{getattr(settings, setting):g}" == f"{float(_SETTING_BACK[setting]):g}"
                return settings.status
            return run, [_SETTING_WORDS[setting], f"set back to {_SETTING_BACK[setting]}"], state

        BLENDER_CASES.append(InBlender("non-finite" if not math.isfinite(_value) else "absurd-size",
                                       f"the light's {_setting} property",
                                       f"{_setting} = {_value:g} ({_source.lower()} lamp)", _setting_case))


def _ies_file(content, fragment, kind):
    def build(bpy, tmp):
        path = tmp / "lamp.ies"
        path.write_bytes(content() if callable(content) else content)
        run, _, _ = _add(source="IES", filepath=str(path))(bpy, tmp)
        return run, [str(path), fragment], None
    return build


def _ies_text(edit):
    def content():
        from caustic_cones.core.ies import ies_text

        text = ies_text(inputs.ring_profile())
        return edit(text).encode()
    return content


def _ies_multiplier_zero(text):
    lines = text.splitlines()
    tilt = next(i for i, line in enumerate(lines) if line.startswith("TILT="))
    numbers = lines[tilt + 1].split()
    numbers[2] = "0"                        # the candela multiplier
    lines[tilt + 1] = " ".join(numbers)
    return "\n".join(lines) + "\n"


for _kind, _name, _content, _fragment in [
        ("empty", "empty", b"", "empty"), ("binary", "binary", binary_bytes(), ""),
        ("truncated", "truncated", _ies_text(lambda t: t[:len(t) // 2]), ""),
        ("out-of-range", "candela multiplier 0", _ies_text(_ies_multiplier_zero), "emits no light"),
        ("non-finite", "[_FLAME_POWER_W] inf", _ies_text(lambda t: t.replace("[_FLAME_POWER_W] 1", "[_FLAME_POWER_W] inf")),
         "")]:
    BLENDER_CASES.append(InBlender(_kind, "Add > Light > Caustic Cone (IES file)", _name, _ies_file(_content, _fragment,
                                                                                                    _kind)))


def _hall(bpy):
    bpy.ops.caustic_cones.build_mosque(section="test")


PLAN_DAMAGE = {
    "not JSON": ("corrupt", "{naves: 11", "not valid JSON"),
    "truncated JSON": ("truncated", None, "not valid JSON"),
    "a JSON list": ("wrong-type", "[1, 2]", "expected a JSON object"),
    "a qibla azimuth of NaN": ("non-finite", '{"qibla_azimuth_deg": NaN}', "qibla_azimuth_deg"),
    "a roof height in words": ("wrong-type", '{"roof_height": "high"}', "roof_height"),
    "an unknown key": ("corrupt", '{"minaret": 1}', "unknown keys"),
}
for _operator_name, _call in (("Place Jar Lamps", "place_jar_lamps"), ("Place Polycandela", "place_polycandela"),
                              ("Reading Light (Lux Map)", "lux_map")):
    for _name, (_kind, _text, _fragment) in PLAN_DAMAGE.items():
        def _plan(bpy, tmp, text=_text, fragment=_fragment, call=_call):
            _hall(bpy)
            scene = bpy.context.scene
            scene["cc_mosque_plan"] = text if text is not None else scene["cc_mosque_plan"][:40]
            bpy.context.scene.render.filepath = str(tmp / "render")

            def run():
                getattr(bpy.ops.caustic_cones, call)(**({"out": str(tmp / "lux")} if call == "lux_map" else {}))
            return run, ["cc_mosque_plan", fragment], lambda: sorted(o.name for o in bpy.data.objects)

        BLENDER_CASES.append(InBlender(_kind, f"{_operator_name} (scene's hall plan)", _name, _plan))


def _build(**settings):
    def build(bpy, tmp):
        def run():
            bpy.ops.caustic_cones.build_mosque(section="test", **settings)
        return run, [next(iter(settings))], None
    return build


BLENDER_CASES.append(InBlender("non-finite", "Build Córdoba hall", "qibla azimuth NaN", _build(qibla_azimuth=math.nan)))
BLENDER_CASES.append(InBlender("wrong-type", "Build Córdoba hall", "naves 7-2", _build(naves="7-2")))


def markdown():
    """The corpus by kind and by target (what reports/bench/hard_cases.md lists), as Markdown."""
    from collections import Counter

    rows = CASES + BLENDER_CASES + SCRIPT_CASES
    by_kind = Counter(c.kind for c in rows)
    by_target = Counter(c.target for c in rows)
    by_class = Counter(type(c).__name__ for c in rows)
    lines = [f"{len(rows)} cases in `tests/bad_input/corpus.py` (counted by `python tests/bad_input/corpus.py`): "
             f"{by_class['Cli']} through the command line (exit 2, one `error:` line naming the file and the cause, "
             f"nothing written), {by_class['Api']} through the Python API (InputError or the interface's ValueError, "
             f"one line), {by_class['InBlender']} through operators, properties and update callbacks (ERROR + "
             f"CANCELLED or the light's status, the file's datablocks unchanged), {by_class['Script']} through "
             f"`scenes/render.py` (the farm script: exit 2, one `error:` line, nothing written), "
             f"{by_class['Answers']} odd but valid inputs that must give the right answer.", "",
             "| kind | cases |", "|---|---|"]
    lines += [f"| {kind} | {by_kind[kind]} |" for kind in KINDS if by_kind[kind]]
    lines += ["", "| target | cases |", "|---|---|"]
    lines += [f"| `{target}` | {count} |" for target, count in sorted(by_target.items())]
    known = [c for c in rows if getattr(c, "known_failure", "")]
    if known:
        lines += ["", f"{len(known)} of them are strict expected failures: " + "; ".join(
            f"`{c.target}` {c.name}" for c in known) + f" ({known[0].known_failure})."]
    lines += ["", "Kill tests (SIGINT, SIGTERM, and SIGINT to a run started with it ignored, as a background job is):",
              "", "| command | moments | test |", "|---|---|---|"]
    for command, moments, test in kill_moments():
        lines.append(f"| `{command}` | {len(moments)}: {'; '.join(moments)} | `{test}` |")
    return "\n".join(lines)


def kill_moments():
    """(command, [moment names], test file) of every kill test, read from the tests' own tables."""
    import importlib

    tests = os.path.dirname(HERE)
    for folder in (tests, os.path.join(tests, "rig"), os.path.join(tests, "scenes")):
        if folder not in sys.path:
            sys.path.insert(0, folder)
    kills = importlib.import_module("test_kills")
    rig = importlib.import_module("test_interrupts")
    out = [("rig", list(rig.MOMENTS) + ["started with SIGINT ignored", "the second of two configurations"],
            "tests/rig/test_interrupts.py"),
           ("fit", list(kills.FIT_MOMENTS), "tests/bad_input/test_kills.py"),
           ("validate", list(kills.VALIDATE_MOMENTS), "tests/bad_input/test_kills.py"),
           ("bench --quick", list(kills.BENCH_MOMENTS), "tests/bad_input/test_kills.py")]
    try:
        blender = importlib.import_module("test_kills_blender")
    except BaseException:          # pytest's skip (no bpy) is not an Exception
        return out
    door = importlib.import_module("test_render_door")
    return out + [("mosque --out", list(blender.MOSQUE_MOMENTS), "tests/bad_input/test_kills_blender.py"),
                  ("lux-map", list(blender.LUX_MOMENTS), "tests/bad_input/test_kills_blender.py"),
                  ("floor-map --engine cycles", list(blender.FLOOR_MOMENTS), "tests/bad_input/test_kills_blender.py"),
                  ("scenes/render.py", list(door.MOMENTS), "tests/scenes/test_render_door.py")]


BEGIN = "<!-- corpus: generated by `python tests/bad_input/corpus.py --write`; do not edit by hand -->"
END = "<!-- end of the generated corpus -->"


def write(report):
    """Replace the generated block of ``report`` (reports/bench/hard_cases.md) with :func:`markdown`."""
    text = Path(report).read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{report}: no generated corpus block ({BEGIN!r} ... {END!r})")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    Path(report).write_text(head + BEGIN + "\n\n" + markdown() + "\n\n" + END + tail)


if __name__ == "__main__":
    if "--write" in sys.argv:
        write(os.path.join(inputs.ROOT, "reports", "bench", "hard_cases.md"))
    else:
        print(markdown())
