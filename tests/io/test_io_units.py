import numpy as np
import pytest

from rigid.exceptions import UnitError
from rigid.units import UNITS, from_si, split_unit, to_si, unit_factor


@pytest.mark.parametrize("header, name, unit", [
    ("z_left [mm]", "z_left", "mm"),
    ("  p_left_a[bar] ", "p_left_a", "bar"),
    ("q_left_a [l/min]", "q_left_a", "l/min"),
    ("t", "t", None),
    ("t []", "t", None),
    ("z [µm]", "z", "µm"),
])
def test_split_unit(header, name, unit):
    assert split_unit(header) == (name, unit)


@pytest.mark.parametrize("value, unit, quantity, si", [
    (1500.0, "ms", "time", 1.5),
    (2.0e6, "us", "time", 2.0),
    (3.0e9, "ns", "time", 3.0),
    (12.5, "mm", "length", 0.0125),
    (250.0, "um", "length", 250e-6),
    (250.0, "µm", "length", 250e-6),
    (100.0, "bar", "pressure", 1e7),
    (3.0, "MPa", "pressure", 3e6),
    (250.0, "kPa", "pressure", 2.5e5),
    (1.0, "psi", "pressure", 6894.757293168361),
    (60.0, "l/min", "flow", 1e-3),
    (60.0, "L/min", "flow", 1e-3),
    (5.0, "cm3/s", "flow", 5e-6),
    (2.0, "kN", "force", 2000.0),
])
def test_to_si(value, unit, quantity, si):
    np.testing.assert_allclose(to_si(value, unit, quantity=quantity), si, rtol=1e-15)
    np.testing.assert_allclose(from_si(si, unit, quantity=quantity), value, rtol=1e-15)


def test_no_unit_is_si_and_no_copy():
    x = np.arange(3.0)
    assert to_si(x, None, quantity="length") is x


def test_unknown_unit_names_channel():
    with pytest.raises(UnitError, match=r"log\.csv, channel z_left: unit \[furlong\] is unknown"):
        unit_factor("furlong", quantity="length", path="log.csv", channel="z_left")


def test_wrong_quantity():
    with pytest.raises(UnitError, match=r"\[bar\] is a pressure unit but the channel is a length"):
        unit_factor("bar", quantity="length", path="log.csv", channel="z_left")


def test_every_unit_has_positive_factor():
    assert all(f > 0 and q in {"time", "length", "pressure", "flow", "force"} for q, f in UNITS.values())
