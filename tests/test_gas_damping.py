"""Gas damping of the proof mass (latchopt.model.gas_damping): closed forms, Table 3.2, CLI."""

import math

import pytest

from latchopt import SensorDesign, latch_threshold
from latchopt.actuators.materials import mean_free_path
from latchopt.model.gas_damping import AIR_VISCOSITY, gas_damping

D1, D2 = SensorDesign.named("design1"), SensorDesign.named("design2")


@pytest.mark.core
def test_the_slide_film_is_couette_with_slip():
    area = D2.proof_mass_area
    wide = gas_damping(D2, gap=1e-3)  # Kn ~ 7e-5: the continuum film
    assert wide == pytest.approx(AIR_VISCOSITY * area / 1e-3, rel=2e-4)
    kn = float(mean_free_path(298.0, 101325.0)) / 2e-6
    assert gas_damping(D2) == pytest.approx(AIR_VISCOSITY * area / 2e-6 / (1 + 2 * kn), rel=1e-12)
    low = [gas_damping(D2, pressure=p) for p in (1.0, 0.1)]  # free molecular: in proportion to p
    assert low[0] / low[1] == pytest.approx(10.0, rel=1e-3)
    assert gas_damping(D2, top_gap=2e-6) == pytest.approx(2 * gas_damping(D2))


@pytest.mark.core
@pytest.mark.parametrize("design, k_measured, zeta_measured", [(D1, 0.412, 0.102), (D2, 0.907, 0.045)])
def test_the_film_accounts_for_the_measured_damping_of_table_3_2(design, k_measured, zeta_measured):
    """No parameter fitted: the 2 um film under the mass gives 0.083 and 0.049 against 0.102 and 0.045."""
    zeta = gas_damping(design) / (2 * math.sqrt(k_measured * design.lumped().M))
    assert zeta == pytest.approx(zeta_measured, rel=0.25)


def test_damping_raises_the_threshold_and_vacuum_takes_it_away():
    free = latch_threshold(D2, 0.3).threshold_g
    air = latch_threshold(D2, 0.3, damping=gas_damping(D2)).threshold_g
    vac = latch_threshold(D2, 0.3, damping=gas_damping(D2, pressure=1e-3)).threshold_g
    assert air > free + 1.0 and abs(vac - free) < 0.02


@pytest.mark.core
@pytest.mark.parametrize("bad", [dict(pressure=0.0), dict(pressure=-1.0), dict(gap=0.0), dict(gap="2 s"),
                                 dict(top_gap=-1e-6), dict(temperature=math.nan)])
def test_bad_gas_arguments_are_refused(bad):
    with pytest.raises(ValueError):
        gas_damping(D2, **bad)


@pytest.mark.parametrize("args, name", [
    (["--gas-damping", "--pressure", "0"], "--pressure"), (["--gas-damping", "--pressure", "5um"], "--pressure"),
    (["--gas-damping", "--substrate-gap", "-1um"], "--substrate-gap"), (["--pressure", "1Pa"], "--pressure"),
])
def test_bad_gas_options_are_one_line(args, name):
    from conftest import cli

    r = cli("threshold", "--mu", "0.3", *args)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and name in r.stderr, r.stderr


def test_an_explicit_zero_damping_still_conflicts_with_the_gas_film_and_settings_are_recorded():
    from conftest import cli

    for other in (["--damping", "0"], ["--damping-ratio", "0"]):
        r = cli("simulate", "--accel", "120", "--gas-damping", *other)
        assert r.returncode == 2 and "--gas-damping" in r.stderr, r.stderr
    import json

    j = cli("threshold", "--mu", "0.3", "--gas-damping", "--pressure", "18.67Pa", "--material", "silicon-110",
            "--json")
    out = json.loads(j.stdout)
    assert out["material"] == "silicon-110" and out["gas_damping"]["pressure"] == "18.67Pa"
    assert out["damping_N_s_m"] > 0


def _problem(tmp_path, extra: str):
    from latchopt.optimize.specs import load_problem

    p = tmp_path / "p.toml"
    p.write_text('name = "g"\nobjectives = ["footprint"]\ncriterion = "full"\n[variables]\nwl = ["7um", "9um"]\n'
                 '[fixed]\nbase = "design2"\n[friction]\nmu = [0.3]\n[constraint]\ntarget_g = 100\nwindow_g = 10\n'
                 + extra)
    return load_problem(p)


def test_a_gas_damping_table_damps_every_threshold_of_an_evaluation(tmp_path):
    """issue 25: [gas_damping] in a problem spec: the record's threshold is the damped search's,
    and a spec without the table keeps its fingerprint (the archives' specs do not change)."""
    from latchopt.optimize.evaluation import evaluate_design

    plain = _problem(tmp_path, "")
    damped = _problem(tmp_path, '[gas_damping]\npressure = "101.325kPa"\nsubstrate_gap = "2um"\n')
    d = SensorDesign.named("design2")
    c = gas_damping(d, pressure=101325.0, gap=2e-6)
    rec = evaluate_design(damped, (8e-6,))
    assert rec["threshold_g_mu0.3"] == latch_threshold(d, 0.3, damping=c).threshold_g
    assert rec["threshold_g_mu0.3"] > evaluate_design(plain, (8e-6,))["threshold_g_mu0.3"]
    assert "gas_damping" not in plain.to_dict() and damped.to_dict()["gas_damping"]["pressure"] == 101325.0


@pytest.mark.parametrize("table, fragment", [
    ('[gas_damping]\npressure = "1um"\n', "gas_damping.pressure = '1um' is a length"),
    ('[gas_damping]\npressure = 0\n', "gas_damping.pressure = 0 is outside"),
    ('[gas_damping]\ngap = "2um"\n', "unknown key(s) gap"),
    ('[gas_damping]\npressure = "101.325kPa"\n[search]\nscreen = "1dof-single"\n', "cannot screen a damped design"),
])
def test_a_bad_gas_damping_table_is_one_line(tmp_path, table, fragment):
    from latchopt.errors import SpecError

    with pytest.raises(SpecError) as info:
        _problem(tmp_path, table)
    assert "\n" not in str(info.value) and "p.toml" in str(info.value) and fragment in str(info.value), str(info.value)
