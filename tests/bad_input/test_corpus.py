"""Runs every row of the bad-input corpus (corpus.py): one clear line, the right status, nothing written.

Command-line rows run in this process through ``caustic_cones.cli.main`` (a subprocess per row
would make the corpus minutes long), with the file descriptors captured (capfd), so a line a C++
library prints itself counts too; the kill tests, which need a process of their own, are in
test_kills.py.
"""
import os

import pytest

from caustic_cones.cli import main

import corpus
from interrupting import tree


def _id(row):
    return f"{type(row).__name__}-{row.target}-{row.name}".replace(" ", "_")


def _param(row):
    known = getattr(row, "known_failure", "")
    marks = [pytest.mark.xfail(strict=True, reason=known)] if known else []
    return pytest.param(row, id=_id(row), marks=marks + ([pytest.mark.slow] if getattr(row, "slow", False) else []))


def _unregister_the_extension():
    import bpy

    import caustic_cones

    if hasattr(bpy.types.Light, "caustic_cone"):
        caustic_cones.unregister()


@pytest.mark.parametrize("row", [_param(row) for row in corpus.CASES])
def test_row(row, tmp_path, capfd, request):
    if row.needs == "bpy":
        request.getfixturevalue("blender")      # a factory-fresh file before and after: lux-map registers the add-on
        request.addfinalizer(_unregister_the_extension)
    elif row.needs and not os.path.exists(row.needs):
        pytest.skip(f"{row.needs} not rendered")
    if isinstance(row, corpus.Answers):
        row.build(tmp_path)()
        return
    if isinstance(row, corpus.Api):
        call, fragments = row.build(tmp_path)
        before = tree(tmp_path)
        with pytest.raises(ValueError) as caught:    # InputError, or the ValueError of a programming interface
            call()
        message = str(caught.value)
        assert "\n" not in message.strip(), message
        for fragment in fragments:
            assert fragment in message, (fragment, message)
        assert tree(tmp_path) == before, "the call wrote or changed a file"
        return
    argv, fragments = row.build(tmp_path)
    argv = [str(a) for a in argv]
    before = tree(tmp_path)
    capfd.readouterr()
    try:
        status = main(argv)
    except SystemExit as exit:          # argparse's refusal
        status = exit.code
    out, err = capfd.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == row.status, (status, err[-2000:])
    assert "Traceback" not in err
    if row.argparse:
        assert sum("error:" in line for line in lines) == 1, err
    else:
        assert len(lines) == 1 and lines[0].startswith("error: "), err
    for fragment in fragments:
        assert fragment in lines[-1], (fragment, lines[-1])
    assert tree(tmp_path) == before, "the command wrote or changed a file"


def test_the_report_lists_the_corpus_as_it_is():
    """reports/bench/hard_cases.md holds `python tests/bad_input/corpus.py --write`'s output, not a hand count."""
    report = os.path.join(corpus.inputs.ROOT, "reports", "bench", "hard_cases.md")
    with open(report, encoding="utf-8") as stream:
        text = stream.read()
    assert corpus.markdown() in text, "run `python tests/bad_input/corpus.py --write`"
