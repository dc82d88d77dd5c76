"""What the service refuses or answers on the edges of its input: files too large to read,
numbers beyond the database's columns, ids and pages beyond any row, and the uploader's view
of a server that answers something other than the service (a redirect, a page that is not
JSON). Every refusal is one line; none is a 500 of the server."""

import pytest
import xarray as xr

from service_support import db_url, postgres, real_run, server  # noqa: F401  (fixtures)
from sphbench.service import client, validate


def _post(server, token, data: bytes) -> client.Reply:
    return client.post(server.url, "p", token, data, "main", "abcdef12", tries=1)


def test_a_long_gate_dimension_or_too_many_variables_is_refused_before_any_value_is_read(server, real_run, tmp_path,
                                                                                         monkeypatch):
    token = server.token("p")
    with xr.open_dataset(real_run) as ds:
        base = ds.load()
    n = validate.MAX_METRICS + 1
    long = base.drop_dims("gate")
    long["gate"] = ("gate", [f"m{k}" for k in range(n)])
    long["gate_passed"] = ("gate", [1] * n)
    long.to_netcdf(tmp_path / "long.nc")
    many = base.copy()
    for k in range(validate.MAX_VARIABLES):
        many[f"extra{k}"] = 0.0
    many.to_netcdf(tmp_path / "many.nc")
    read = []
    real_values = validate._values
    monkeypatch.setattr(validate, "_values", lambda var: read.append(var.name) or real_values(var))
    reply = _post(server, token, (tmp_path / "long.nc").read_bytes())
    assert (reply.kind, reply.http_status) == ("refused", 400) and f"{n} gates: at most" in reply.detail, reply
    assert read == []  # refused from the dimension's length alone
    reply = _post(server, token, (tmp_path / "many.nc").read_bytes())
    assert reply.http_status == 400 and "variables: at most" in reply.detail and "\n" not in reply.detail, reply
    assert read == [] and server.count("run") == 0

