"""Fuzzed input: the case loader and the ``--set`` parser answer anything with a Case or a
one-line CaseError, never another exception."""

import tomli_w
from hypothesis import HealthCheck, given, settings, strategies as st

from sphbench import case as case_mod
from sphbench.case import COMMON_SCHEMA, CaseError, Field
from sphbench.sweep import split_values
from sphbench.kinds import get as get_kind, names

KINDS = names()

SCALARS = st.one_of(st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-1e3, 1e3), st.integers(-5, 50), st.text(max_size=12),
                    st.sampled_from(["tait", "linear", "poly6", "wendland_c2", "penalty", "wall_particles", "ci"]))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=8)


def schema_keys(schema, prefix=""):
    for key, spec in schema.items():
        if isinstance(spec, dict):
            yield from schema_keys(spec, f"{prefix}{key}.")
        elif isinstance(spec, Field) or spec is None:
            yield prefix + key


def every_key():
    """(case name, dotted key) for every schema key of every kind, on a case of that kind."""
    pairs = []
    for kind_name in KINDS:
        kind = get_kind(kind_name)
        case = next(n for n in case_mod.case_names() if case_mod.load(n).kind == kind_name)
        schema = getattr(kind, "SCHEMA", None) or dict(COMMON_SCHEMA, geometry=kind.GEOMETRY_SCHEMA)
        pairs += [(case, k) for k in schema_keys(schema)]
        pairs += [(case, f"gates.{m}.max") for m in list(kind.METRICS)[:2]] + [(case, "in_3d.dimension")]
    return pairs


KEYS = every_key()


def loads_or_case_error(name, overrides):
    try:
        case = case_mod.load(name, overrides)
    except CaseError as e:
        assert "\n" not in str(e) and str(e)
        return None
    assert case.params and case.digest()
    return case


def test_every_schema_key_is_fuzzed():
    assert len(KEYS) > 60 and {k for _, k in KEYS} >= {"physics.eos.sound_speed", "time.outputs",
                                                        "resolution.particles_across", "geometry.tank"}


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(KEYS), VALUES)
def test_any_value_for_any_key(pair, value):
    name, key = pair
    loads_or_case_error(name, [(key, value)])


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(KEYS), st.text(max_size=30))
def test_any_set_text(pair, text):
    name, key = pair
    try:
        overrides = [case_mod.parse_override(f"{key}={text}")]
    except CaseError as e:
        assert "\n" not in str(e)
        return
    loads_or_case_error(name, overrides)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_any_set_argument(text):
    for parse in (case_mod.parse_override, split_values):
        try:
            parse(text)
        except CaseError as e:
            assert "\n" not in str(e)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=st.one_of(st.dictionaries(st.sampled_from(["kind", "description", "tags", "dimension", "geometry",
                                                      "resolution", "physics", "time", "gates", "in_3d", "solver",
                                                      "stability", "x"]), VALUES, max_size=8),
                     st.dictionaries(st.text(max_size=6), VALUES, max_size=4)),
       kind=st.sampled_from([*KINDS, "nope"]))
def test_any_case_document(tmp_path, doc, kind):
    path = tmp_path / "fuzzed.toml"
    path.write_text(tomli_w.dumps({"kind": kind, **doc}) if "kind" not in doc else tomli_w.dumps(doc))
    loads_or_case_error(str(path), None)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=200))
def test_any_file_text(tmp_path, text):
    path = tmp_path / "garbage.toml"
    path.write_text(text)
    loads_or_case_error(str(path), None)


@given(st.sampled_from([k for k in KEYS if k[1] in ("physics.eos.sound_speed", "time.end", "time.cfl",
                                                    "resolution.support_ratio", "physics.gravity",
                                                    "time.outputs")]),
       st.sampled_from([float("nan"), float("inf"), -float("inf")]), st.booleans())
def test_non_finite_numbers_are_refused(pair, bad, in_array):
    name, key = pair
    value = [0.0, bad] if in_array or key == "physics.gravity" else bad
    assert loads_or_case_error(name, [(key, value)]) is None


def test_a_malformed_set_value_is_an_error_a_bare_word_a_string():
    import pytest

    with pytest.raises(CaseError, match="not a TOML value"):
        case_mod.parse_override("physics.gravity=[1,")
    assert case_mod.parse_override("physics.eos.kind=linear") == ("physics.eos.kind", "linear")
    assert case_mod.parse_override("time.end=0.5") == ("time.end", 0.5)
