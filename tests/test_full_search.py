"""The opt-in "full"-criterion search (``method="full-secant"``): a valid bracket in fewer simulations."""

import inspect

import pytest

from latchopt import SensorDesign, latch_threshold, simulate
from latchopt.model.pulses import half_sine


@pytest.mark.parametrize("name", ["design2", "table4.4"])
def test_full_secant_bracket_is_valid_and_cheaper(name):
    design, pulse = SensorDesign.named(name), half_sine(5.9e-3)
    new = latch_threshold(design, 0.3, pulse=pulse, method="full-secant")
    current = latch_threshold(design, 0.3, pulse=pulse, criterion="full")
    lo, hi = new.bracket
    assert new.latches and new.method == "full-secant" and new.criterion == "full"
    assert new.threshold_g == hi and 0 < hi - lo <= 0.01
    # the bracket's ends, simulated afresh under the full criterion
    assert simulate(design, hi, 0.3, pulse=pulse, criterion="full").latched
    assert not simulate(design, lo, 0.3, pulse=pulse, criterion="full").latched
    assert new.simulations == len(new.history) < current.simulations
    assert new.threshold_g == pytest.approx(current.threshold_g, abs=0.01)


def test_full_secant_is_opt_in_and_full_only():
    design = SensorDesign.named("design2")
    with pytest.raises(ValueError, match="full-secant"):
        latch_threshold(design, 0.3, method="full-secant", criterion="first-stop")
    with pytest.raises(ValueError, match="full-secant"):
        latch_threshold(design, 0.3, method="full-secant", model="1dof-single")
    assert inspect.signature(latch_threshold).parameters["method"].default == "margin"


def test_threshold_command_offers_full_secant():
    import json

    from conftest import cli_forked

    r = cli_forked("threshold", "--method", "full-secant", "--mu", "0.3", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    api = latch_threshold(SensorDesign.named("design2"), 0.3, method="full-secant")
    assert out["method"] == "full-secant" and out["thresholds"]["0.3"]["threshold_g"] == api.threshold_g
    for bad in (["--criterion", "first-stop"], ["--model", "1dof"]):
        r = cli_forked("threshold", "--method", "full-secant", *bad)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and r.stdout == "" and len(lines) == 1, (r.stdout, r.stderr)
        assert lines[0].startswith("error: --method full-secant:") and "'full'" in lines[0]
