"""The Blender rows of the bad-input corpus: operators report ERROR and cancel, properties and update
callbacks say why in the light's status, and the file is left as it was (its datablock counts and
the light's settings). Each row starts from a factory-fresh file with the extension registered."""
import pytest

import corpus
from tests.conftest import datablock_counts


@pytest.mark.parametrize("row", corpus.BLENDER_CASES,
                         ids=[f"{row.target}-{row.name}".replace(" ", "_") for row in corpus.BLENDER_CASES])
def test_row(row, addon, tmp_path):
    bpy = addon
    run, fragments, state = row.build(bpy, tmp_path)
    before, snapshot = datablock_counts(bpy), state() if state else None
    listing = sorted(p.name for p in tmp_path.iterdir())
    if row.target.endswith(("property", "(update callback)")):
        message = run()
    else:
        with pytest.raises(RuntimeError) as caught:     # what bpy.ops raises for an operator's ERROR report
            run()
        message = str(caught.value)
    assert message and "\n" not in message.strip() and "Traceback" not in message, message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    assert datablock_counts(bpy) == before
    if state:
        assert state() == snapshot
    assert sorted(p.name for p in tmp_path.iterdir()) == listing, "a file was written"
