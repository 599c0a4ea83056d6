"""DeviceInfo, what the methods know of the device (sampled/methods/device_info.py)."""

from __future__ import annotations

import math

import pytest

from hapticsim import load_scenario, scenario_card
from hapticsim.sampled.methods.device_info import DeviceInfo

from .conftest import MJCF_DEVICE, WALL


def test_from_the_model_card():
    """The methods' device numbers are the compiled model's: the MJCF's 9 N·s/m and 0.8 N on
    every axis, and each axis's apparent mass (2.7, 2.2, 1.7 kg for x, y, z)."""
    card = scenario_card(load_scenario(WALL, MJCF_DEVICE))
    info = DeviceInfo.from_axis_cards(card.device)
    assert info.damping == (9.0, 9.0, 9.0)
    assert info.friction == (0.8, 0.8, 0.8)
    assert info.mass == pytest.approx((2.7, 2.2, 1.7), rel=1e-6)
    assert info.min_damping == 9.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"damping": (1.0, -1.0, 1.0), "mass": (1.0, 1.0, 1.0)}, "damping"),
        ({"damping": (1.0, 1.0), "mass": (1.0, 1.0, 1.0)}, "damping"),
        ({"damping": (1.0, 1.0, 1.0), "mass": (1.0, 0.0, 1.0)}, "mass"),
        ({"damping": (1.0, 1.0, 1.0), "mass": (1.0, 1.0, math.nan)}, "mass"),
        ({"damping": (1.0, 1.0, 1.0), "mass": (1.0, 1.0, 1.0), "friction": (0, 0, -1)}, "fric"),
    ],
)
def test_rejects_impossible_devices(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DeviceInfo(**kwargs)
