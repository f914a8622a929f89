"""parse_quantity / parse_assignment: SI values from text with an optional unit."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from latchopt.units import parse_assignment, parse_quantity


@pytest.mark.parametrize("text, value", [
    ("2mm", 2e-3), ("20.5um", 20.5e-6), ("20.5µm", 20.5e-6), ("20.5μm", 20.5e-6), ("3 nm", 3e-9),
    ("1.5e-3", 1.5e-3), ("160GPa", 160e9), ("5.9ms", 5.9e-3), ("12us", 12e-6), ("2 m", 2.0), ("-4um", -4e-6),
    (".5mm", 0.5e-3), ("7", 7.0),
])
def test_units_scale_to_si(text, value):
    assert parse_quantity(text) == value  # exact: the scaling is done in decimal


@given(mantissa=st.integers(min_value=-10**6, max_value=10**6), exponent=st.integers(min_value=-6, max_value=6),
       unit=st.sampled_from([("m", 0), ("mm", -3), ("um", -6), ("nm", -9), ("ms", -3), ("GPa", 9)]))
def test_decimal_scaling_is_exact(mantissa, exponent, unit):
    """'<digits>e<k><unit>' is the float nearest to the decimal number, as float('...e<k+shift>') gives."""
    name, shift = unit
    text = f"{mantissa}e{exponent}{name}"
    assert parse_quantity(text) == float(f"{mantissa}e{exponent + shift}")


@pytest.mark.parametrize("text, fragment", [
    ("2parsecs", "unknown unit"), ("abc", "cannot read"), ("", "cannot read"), ("1e999", "not finite"),
    ("1e999mm", "not finite"), ("2 mm mm", "cannot read"),
])
def test_bad_quantities_are_refused(text, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_quantity(text)


def test_assignment():
    assert parse_assignment("Lf=2mm") == ("Lf", 2e-3)
    assert parse_assignment(" wl = 3um ") == ("wl", 3e-6)
    for bad in ("Lf", "=2mm", "Lf=", "Lf=2furlongs"):
        with pytest.raises(ValueError):
            parse_assignment(bad)
    assert not math.isnan(parse_assignment("t=20um")[1])
