"""parse_quantity / parse_assignment: SI values from text with an optional unit."""

import math
from pathlib import Path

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


@pytest.mark.parametrize("text", ["0\n", "Lf\n", "a\r\n"])
def test_a_key_or_run_name_with_a_trailing_line_break_is_quoted_not_bare(text):
    """``$`` matches before a final newline, so the name patterns must match the whole string:
    a key ``"0\\n"`` is shown escaped (the message stays one line) and is not a run name."""
    from latchopt.optimize.specs import SpecError, check_run_name
    from latchopt.units import show_key

    shown = show_key(text)
    assert shown.isprintable() and shown != text
    with pytest.raises(SpecError):
        check_run_name(text)


def test_an_unknown_key_with_a_line_break_names_the_file_in_one_line(tmp_path):
    """The fuzz case CI found (case945): ``"0\\n" = 0`` in a run spec."""
    from latchopt.optimize.specs import SpecError, load_run

    data = Path(__file__).parent / "data"
    (tmp_path / "problem.toml").write_text((data / "tiny-problem.toml").read_text())
    (tmp_path / "run.toml").write_text('problem = "problem.toml"\nseed = 3\n"0\\u000a" = 0\n'
                                       '[termination]\ngenerations = 1\n')
    with pytest.raises(SpecError) as info:
        load_run(str(tmp_path / "run.toml"))
    assert "\n" not in str(info.value) and "run.toml" in str(info.value) and "'0\\n'" in str(info.value)
