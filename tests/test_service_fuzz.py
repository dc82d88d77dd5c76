"""Fuzzed uploads: whatever bytes, attribute values, branch or commit arrive, the server's
validation answers with a Sample or a one-line ``Refused``, never another exception (which
the server would turn into a 500), and a name it accepts holds no path separator."""

import math

import numpy as np
import xarray as xr
from hypothesis import HealthCheck, given, settings, strategies as st

from service_support import real_run  # noqa: F401  (a fixture)
from sphbench.service import validate

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
VALUES = st.one_of(st.text(max_size=40), st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                   st.sampled_from(["../x", "a/b", "a\\b", "", " ", "\0", "hydrostatic", "0" * 300]))
ATTRS = ("case", "solver", "solver_version", "run_key", "parameters_digest", "status", "machine_id", "parameters",
         "overrides", "particle_steps_per_s", "steps", "threads")


def _one_line(e: validate.Refused) -> None:
    assert str(e) and "\n" not in str(e)


@FUZZ
@given(st.binary(max_size=2000), st.sampled_from([b"", b"CDF\x01", b"CDF\x02", b"\x89HDF\r\n\x1a\n"]))
def test_random_bytes_are_refused_in_one_line(tail, head):
    try:
        validate.parse(head + tail, "main", "abcdef12")
    except validate.Refused as e:
        _one_line(e)
    else:
        raise AssertionError("random bytes accepted")


@FUZZ
@given(changes=st.dictionaries(st.sampled_from(ATTRS), VALUES, min_size=1, max_size=4),
       metric=st.floats(allow_nan=True, allow_infinity=True), branch=st.text(max_size=20),
       commit=st.text(alphabet="0123456789abcdefxyz /", max_size=20))
def test_any_attributes_metric_branch_or_commit_give_a_sample_or_one_line(real_run, tmp_path_factory, changes, metric,
                                                                           branch, commit):
    with xr.open_dataset(real_run) as ds:
        ds = ds.load()
    ds.attrs.update(changes)
    ds["max_speed"] = xr.DataArray(np.float64(metric), attrs={"role": "metric"})
    path = tmp_path_factory.mktemp("fuzz") / "results.nc"
    ds.to_netcdf(path, engine="netcdf4")
    try:
        sample = validate.parse(path.read_bytes(), branch, commit)
    except validate.Refused as e:
        _one_line(e)
        return
    for name in (sample.attrs["case"], sample.attrs["solver"], sample.branch):
        assert "\\" not in name and "\0" not in name and ".." not in name.split("/")
    assert "/" not in sample.attrs["case"] + sample.attrs["solver"]
    assert all(math.isfinite(v) for v in sample.metrics.values())
