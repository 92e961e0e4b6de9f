"""The field plant's wheel-soil curve from Python: the same numbers as the library's curve,
and bad arguments raising ScenarioError naming the argument."""

import numpy as np
import pytest

import tdadp


def test_soil_curve_gives_the_test_bed_curves_as_arrays():
    c = tdadp.soil_curve("toyoura-sand", points=19)
    assert set(c) == {
        "slip",
        "sinkage_m",
        "drawbar_per_load",
        "torque_per_load_radius",
        "resistance_coefficient",
    }
    np.testing.assert_allclose(c["slip"], np.linspace(0.0, 0.9, 19), rtol=0, atol=1e-15)
    # R_C is T/(W r_s) - DP/W by definition, to rounding.
    np.testing.assert_allclose(
        c["resistance_coefficient"],
        c["torque_per_load_radius"] - c["drawbar_per_load"],
        rtol=0,
        atol=1e-15,
    )
    # Drawbar pull grows with driving slip, and a rolling wheel (s = 0) is resisted.
    assert np.all(np.diff(c["drawbar_per_load"]) > 0)
    assert c["drawbar_per_load"][0] < 0 < c["resistance_coefficient"][0]
    # A heavier wheel sinks deeper.
    heavy = tdadp.soil_curve("toyoura-sand", points=19, load_n=120.0)
    assert np.all(heavy["sinkage_m"] > c["sinkage_m"])


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"soil": "mud"}, "soil"),
        ({"soil": "lunar", "load_n": -1.0}, "load_n"),
        ({"soil": "lunar", "radius_m": 0.0}, "radius_m"),
        ({"soil": "lunar", "points": 1}, "points"),
        ({"soil": "lunar", "load_n": 1e6}, "load_n"),
    ],
)
def test_soil_curve_bad_arguments_name_the_argument(kwargs, key):
    soil = kwargs.pop("soil")
    with pytest.raises(tdadp.ScenarioError) as e:
        tdadp.soil_curve(soil, **kwargs)
    assert e.value.key == key
    if kwargs.get("load_n") == 1e6:
        assert "sinks through" in str(e.value)
