"""Lamp set-ups: the text form, the placement keyword arguments, and bad values named."""
import pytest

from caustic_cones.scene.setup import LampSetup


def test_parse_overrides_the_defaults_and_round_trips():
    setup = LampSetup.parse("jar_fill=0, poly_fill=0,jar_count=12,poly=on,jar_fixture=flat")
    assert (setup.jar_fill, setup.poly_fill, setup.jar_count, setup.jar_fixture) == (0.0, 0.0, 12, "flat")
    assert LampSetup.from_dict(setup.to_dict()) == setup
    assert setup.jar_kwargs() == {"fixture": "flat", "fill": 0.0, "lumens": 10.0, "spacing": 3.1, "count": 12,
                                  "height": 3.0}
    assert setup.poly_kwargs()["fixture"] == "cone"
    assert LampSetup().differences(setup) == {"jar_fixture": ("round", "flat"), "jar_fill": (0.5, 0.0),
                                              "jar_count": (None, 12), "poly_fill": (0.5, 0.0)}
    assert "fill 0" in setup.describe() and "12 jar lamps" in setup.describe()
    assert "jar lamps" not in LampSetup.parse("jar=off").describe()


@pytest.mark.parametrize("text, word", [("jar_fill=2", "jar_fill"), ("jar_fill=x", "jar_fill"),
                                        ("colour=red", "key=value"), ("jar_fixture=oval", "jar_fixture"),
                                        ("jar=off,poly=off", "no lamp"), ("jar_count=0", "jar_count"),
                                        ("poly_height=nan", "poly_height"), ("jar_fill", "key=value"),
                                        ("poly=maybe", "on or off")])
def test_bad_values_are_named(text, word):
    with pytest.raises(ValueError, match=word):
        LampSetup.parse(text)


def test_unknown_keys_are_named_in_from_dict():
    with pytest.raises(ValueError, match="unknown keys"):
        LampSetup.from_dict({"jar_colour": "red"})
