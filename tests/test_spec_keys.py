"""The spec keys are declared once (latchopt/optimize/spec_keys.py): the parser, the dataclass
defaults and docs/specs.md follow the declarations, and the fingerprint rule holds for new keys."""

import dataclasses
import json
from pathlib import Path

import pytest

from latchopt.optimize.spec_keys import PROBLEM_KEYS, RUN_KEYS, render_spec_keys_markdown
from latchopt.optimize.specs import ProblemSpec, RunSpec, SpecError, check_run_setting, load_problem, load_run

ROOT = Path(__file__).parent.parent
RUNS = sorted(p.stem for p in (ROOT / "runs").glob("*.toml"))


def test_docs_specs_md_is_the_rendered_declaration():
    committed = (ROOT / "docs" / "specs.md").read_text()
    assert committed == render_spec_keys_markdown(ROOT), (
        "docs/specs.md differs from the key declarations (latchopt/optimize/spec_keys.py): regenerate it with "
        "`python docs/make_specs.py` and commit it")


@pytest.mark.parametrize("table, spec", [(PROBLEM_KEYS, ProblemSpec), (RUN_KEYS, RunSpec)])
def test_dataclass_defaults_are_the_declared_ones(table, spec):
    fields = {f.name: f for f in dataclasses.fields(spec)}
    for f in fields.values():
        path = f.metadata.get("key")
        if path is not None:
            assert f.default == table.default(path), f"{spec.__name__}.{f.name} vs {path}"
    for key in table:  # every key fills a field (or the spec's options)
        assert key.field is None or key.field in fields, key.path


def test_allowed_keys_come_from_the_declarations():
    assert PROBLEM_KEYS.allowed("") == {"name", "description", "variables", "fixed", "pulse", "friction",
                                        "objectives", "constraint", "search", "criterion", "fab", "reset", "survival",
                                        "closure", "second_shock", "gas_damping"}
    assert PROBLEM_KEYS.allowed("gas_damping") == {"pressure", "substrate_gap"}
    assert PROBLEM_KEYS.allowed("fab") == {"bias_step", "spread_bias", "yield"}
    assert PROBLEM_KEYS.allowed("survival") == {"reverse_shock_g", "shock_factor", "effective_length_factor",
                                                "safety_factor", "fracture_stress", "required"}
    assert PROBLEM_KEYS.allowed("fab.yield") == {"bias_mean", "bias_sigma", "mu", "samples", "seed", "window_g",
                                                 "estimator"}
    assert RUN_KEYS.allowed("") == {"name", "description", "problem", "algorithm", "termination", "seed", "n_jobs",
                                    "backend", "scheduler", "hypervolume", "local", "sweep"}
    assert RUN_KEYS.allowed("local") == {"maxiter", "start", "fd_step", "xtol_g", "method", "step"}
    assert RUN_KEYS.allowed("sweep.<variable>") == {"start", "stop", "num"}


def test_run_settings_take_the_declared_bounds():
    for name in ("pop_size", "generations", "seed", "n_jobs", "elitism", "local_maxiter"):
        key = RUN_KEYS.by_field(name)
        assert check_run_setting(name, key.lo, where="f.toml") == key.lo
        with pytest.raises(SpecError, match=f"^f.toml: {key.path} = {key.hi + 1} is outside the allowed range"):
            check_run_setting(name, key.hi + 1, name=key.path, where="f.toml")


def _archived() -> dict[str, str]:
    out = {}
    for name in RUNS:
        meta = ROOT / "runs" / name / "run.json"
        out[name] = json.loads(meta.read_text())["fingerprint"] if meta.exists() else load_run(name, ROOT).fingerprint()
    return out


def _problem_with(tmp_path: Path, extra: str) -> Path:
    text = (ROOT / "problems" / "friction-sensitivity.toml").read_text()
    path = tmp_path / "toy.toml"
    path.write_text(text.replace("[search]\n", f"[search]\n{extra}\n"))
    return path


def test_a_new_key_at_its_default_keeps_every_fingerprint(tmp_path):
    before = _archived()
    assert {n: load_run(n, ROOT).fingerprint() for n in RUNS} == before
    with PROBLEM_KEYS.declared("search.toy_gain", "number", "a toy key", default=1.0, lo=0.0, hi=10.0), \
            RUN_KEYS.declared("local.toy_steps", "integer", "another", default=3, lo=1, hi=9):
        assert "toy_gain" in PROBLEM_KEYS.allowed("search")
        specs = {n: load_run(n, ROOT) for n in RUNS}
        assert {n: s.problem.options for n, s in specs.items()} == {n: {"search.toy_gain": 1.0} for n in RUNS}
        assert {n: s.fingerprint() for n, s in specs.items()} == before  # the new keys at their defaults
        spec = specs["ga-friction"]
        assert "options" not in spec.to_dict() and "options" not in spec.to_dict()["problem"]

        toy = load_problem(_problem_with(tmp_path, "toy_gain = 2.5"))
        assert toy.options == {"search.toy_gain": 2.5}
        changed = dataclasses.replace(spec, problem=toy)
        assert changed.to_dict()["problem"]["options"] == {"search.toy_gain": 2.5}
        assert changed.fingerprint() != spec.fingerprint()
        same = dataclasses.replace(spec, problem=load_problem(_problem_with(tmp_path, "toy_gain = 1.0")))
        assert same.fingerprint() == spec.fingerprint()  # the default, written out
        run = dataclasses.replace(spec, options={"local.toy_steps": 4})
        assert run.fingerprint() != spec.fingerprint()

        bad = _problem_with(tmp_path, "toy_gain = 20")
        with pytest.raises(SpecError) as err:
            load_problem(bad)
        assert str(err.value) == (f"{bad}: search.toy_gain = 20 is outside the allowed range "
                                  "0 <= search.toy_gain <= 10")
    assert "search.toy_gain" not in PROBLEM_KEYS and "local.toy_steps" not in RUN_KEYS
    with pytest.raises(SpecError, match="unknown key"):
        load_problem(_problem_with(tmp_path, "toy_gain = 2.5"))
    assert {n: load_run(n, ROOT).fingerprint() for n in RUNS} == before


def test_a_new_field_at_its_default_is_left_out():
    """The rule at the fields: a field added with a default is no part of to_dict() (nor of the
    fingerprint) while it holds its default."""
    toy = dataclasses.make_dataclass("Toy", [("gain", float, dataclasses.field(default=1.0))], bases=(ProblemSpec,),
                                     frozen=True)
    spec = load_run("ga-friction", ROOT)
    fields = {f.name: getattr(spec.problem, f.name) for f in dataclasses.fields(ProblemSpec)}
    assert dataclasses.replace(spec, problem=toy(**fields)).fingerprint() == spec.fingerprint()
    assert dataclasses.replace(spec, problem=toy(**fields, gain=2.0)).fingerprint() != spec.fingerprint()


def test_fields_older_than_the_rule_keep_their_record():
    spec = load_run("ga-friction", ROOT)
    d = spec.to_dict()
    assert spec.problem.criterion == "first-stop" and "criterion" not in d["problem"]
    full = dataclasses.replace(spec, problem=dataclasses.replace(spec.problem, criterion="full"))
    assert full.to_dict()["problem"]["criterion"] == "full"
    first = dataclasses.replace(spec, problem=dataclasses.replace(spec.problem, criterion="first-stop"))
    assert "criterion" not in first.to_dict()["problem"]  # an archive without one ran "first-stop"
    assert "local_method" not in d and "local_step" not in d  # SLSQP: neither recorded
    pattern = dataclasses.replace(spec, local_method="pattern")
    assert pattern.to_dict()["local_step"] == RUN_KEYS.default("local.step")  # recorded, even at its default
    assert "sweep" in d and dataclasses.replace(spec, generations=1, n_jobs=1).fingerprint() == spec.fingerprint()
