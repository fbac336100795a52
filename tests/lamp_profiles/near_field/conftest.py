"""The fitted crossing cone both near-field test files use."""
import pytest

from caustic_cones.lamp_profiles.builtins import load_builtin
from caustic_cones.lamp_profiles.predict import profile_depth


@pytest.fixture(scope="module")
def crossing():
    profile = load_builtin("round-high")
    assert profile_depth(profile) is not None
    return profile
