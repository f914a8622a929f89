import math

import pytest

from latchopt import DesignError, SensorDesign
from latchopt.model.design import NAMED_DESIGNS

pytestmark = pytest.mark.core


def test_design2_lumped_parameters_match_table_4_1(design2):
    lp = design2.lumped()
    assert lp.M == pytest.approx(2.65e-7, rel=2e-3)
    assert lp.k == pytest.approx(1.324, rel=1e-3)
    assert lp.kc == pytest.approx(5.57e5, rel=2e-3)
    assert lp.natural_frequency == pytest.approx(356, rel=2e-3)  # Table 4.1 f = 356 Hz


def test_table_4_4_optimum_lumped_parameters(optimum):
    lp = optimum.lumped()
    assert lp.M == pytest.approx(396e-9, rel=2e-3)  # 396 ug
    assert lp.k == pytest.approx(2.76, rel=2e-3)
    assert lp.m == pytest.approx(80e-12, rel=1e-2)  # printed "80 ng": 8.0e-11 kg is 80 ng
    assert lp.kl == pytest.approx(0.1, rel=1e-3)


def test_latch_stiffness_of_a23_gives_table_4_1_latch():
    # A.2.3 uses E = 169 GPa for the latch: Eq 4.30 then gives Table 4.1's kl = 4.44 N/m
    d = SensorDesign.named("design2").replace(youngs_modulus=169e9)
    assert d.lumped().kl == pytest.approx(4.44, rel=2e-3)


def test_latch_stiffness_is_a_cantilever_in_bending(design2):
    """Eq 4.30: kl = 3 E I / ll^3 with I = t wl^3 / 12, so kl scales as wl^3 / ll^3 and with E and t."""
    base = design2.lumped().kl
    assert design2.replace(wl=2 * design2.wl).lumped().kl == pytest.approx(8 * base, rel=1e-12)
    assert design2.replace(ll=2 * design2.ll).lumped().kl == pytest.approx(base / 8, rel=1e-12)
    assert design2.replace(t=2 * design2.t).lumped().kl == pytest.approx(2 * base, rel=1e-12)


def test_contact_onset_and_footprint(design2):
    assert design2.contact_onset_travel == pytest.approx(91.9e-6, abs=0.01e-6)
    assert design2.mass_width == pytest.approx(3.1e-3)
    assert design2.Hm + 2 * design2.suspension_band_height == pytest.approx(2.55e-3)
    assert design2.footprint_area == pytest.approx(3.1e-3 * 2.55e-3)


def test_hole_count_is_robust_at_exact_integers(design2):
    # (Wm - 40 um)/60 um is exactly 51 for Design 2; a naive ceil may give 52
    assert design2.etch_holes == 34 * 51


@pytest.mark.parametrize("name", list(NAMED_DESIGNS))
def test_named_designs_build(name):
    d = SensorDesign.named(name)
    assert d.lumped().M > 0


def test_replace_and_keywords(design2):
    d = SensorDesign(Lf=2e-3, Wf=20.5e-6)
    assert d.Hm == design2.Hm and d.Lf == 2e-3
    e = design2.replace(wl=3e-6)
    assert e.wl == 3e-6 and design2.wl == 8e-6
    with pytest.raises(AttributeError):
        design2.wl = 1.0  # frozen


def test_toml_and_dict_round_trip(tmp_path, optimum):
    path = tmp_path / "d.toml"
    path.write_text(optimum.to_toml())
    assert SensorDesign.from_toml(path) == optimum
    assert SensorDesign.from_dict(optimum.to_dict()) == optimum
    (tmp_path / "b.toml").write_text('[design]\nbase = "design2"\nwl = 3e-6\n')
    assert SensorDesign.from_toml(tmp_path / "b.toml") == SensorDesign.named("design2").replace(wl=3e-6)


def test_a_design_file_may_name_its_material(tmp_path):
    """issue 25: a design file takes the material presets as the CLI and specs do; a field it
    gives beats the preset's; a bad name is one line naming the file."""
    (tmp_path / "m.toml").write_text('base = "design1"\nmaterial = "silicon-110"\n')
    d = SensorDesign.from_toml(tmp_path / "m.toml")
    assert d == SensorDesign.named("design1").with_material("silicon-110") and d.youngs_modulus == 169e9
    (tmp_path / "n.toml").write_text('material = "silicon-110"\nyoungs_modulus = "150GPa"\n')
    assert SensorDesign.from_toml(tmp_path / "n.toml").youngs_modulus == 150e9
    (tmp_path / "bad.toml").write_text('base = "design2"\nmaterial = "steel"\n')
    with pytest.raises(DesignError, match=r"bad\.toml: unknown material 'steel'"):
        SensorDesign.from_toml(tmp_path / "bad.toml")


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"Lf": "abc"}, "Lf must be a number"),
        ({"Wf": math.nan}, "Wf must be finite"),
        ({"Hm": math.inf}, "Hm must be finite"),
        ({"wl": 0.0}, "wl = 0 is outside the allowed range 0 < wl"),
        ({"ll": -1e-6}, "ll = -1e-06 is outside"),
        ({"contact_poisson": 0.7}, "contact_poisson"),
        ({"n_series": 2.5}, "n_series must be a whole number"),
        ({"Hm": 50e-6, "Lf": 10e-6}, "non-positive proof mass"),
        ({"di": 50e-6}, "di ="),
    ],
)
def test_bad_input_names_the_field(design2, changes, fragment):
    with pytest.raises(DesignError, match=fragment.replace("(", r"\(")):
        design2.replace(**changes)


def test_unknown_field_and_name():
    with pytest.raises(DesignError, match="unknown design field.*bogus"):
        SensorDesign.from_dict({"bogus": 1.0})
    with pytest.raises(DesignError, match="unknown design 'nope'"):
        SensorDesign.named("nope")


@pytest.mark.core
def test_a_renamed_design_is_refused_with_its_new_name():
    with pytest.raises(DesignError, match="now named 'hybrid-friction-thesis'"):
        SensorDesign.named("hybrid-friction")
    assert SensorDesign.named("hybrid-friction-thesis").wl == pytest.approx(3e-6)
