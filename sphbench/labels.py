"""What a stored run is, in words a person reads: ``dam_break 3D 12 across`` and, after it,
every computed parameter in which the run differs from its case file (``time.end=0.07``).

The case file is read as it is now, at the run's dimension (so a 3D run is measured against
the file's own ``[in_3d]`` settings). Two runs with equal resolved parameters get the same
label, so a label names a history line as the parameters digest does; where the case file
is gone, the run's stored ``--set`` overrides stand in for the difference.

A run is at its case file's own parameters (``at_case_defaults``) when its resolved
parameters are those of the file with no ``--set`` at all and no gate was overridden: a
case's verdict comes from those runs; the others are exploratory.
"""

from __future__ import annotations

import tomllib

import tomli_w

from .case import NOT_COMPUTED, Case, CaseError, dotted
from .ci import current_case

# shown first, in words, rather than as differences
SPOKEN = ("dimension", "resolution.particles_across")


def _computed(params: dict) -> dict[str, object]:
    return dict(dotted({k: v for k, v in params.items() if k not in NOT_COMPUTED}))


def _text(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def _case_file(attrs: dict, overrides: dict) -> Case | None:
    """The run's case file as it is now with ``overrides`` only, or None when it is gone or
    does not take them."""
    try:
        return current_case({**attrs, "overrides": tomli_w.dumps({"set": overrides})})
    except CaseError:
        return None


def _stored_differences(attrs: dict) -> list[str]:
    """The run's own ``--set`` overrides, where no case file says what it differs from."""
    stored = tomllib.loads(attrs.get("overrides") or "").get("set", {})
    return [f"{k}={_text(v)}" for k, v in stored.items() if k.split(".")[0] != "gates" and k not in SPOKEN]


def _differences(attrs: dict, params: dict) -> list[str]:
    dimension = params.get("dimension")
    ref = _case_file(attrs, {"dimension": dimension} if dimension is not None else {})
    if ref is None:
        return _stored_differences(attrs)
    mine, theirs = _computed(params), _computed(tomllib.loads(ref.toml()))  # both as TOML gives them
    return [f"{k}={_text(mine.get(k, 'unset'))}" for k in sorted(mine.keys() | theirs.keys())
            if k not in SPOKEN and mine.get(k) != theirs.get(k)]


def _spoken(attrs: dict, params: dict) -> str:
    words = [attrs.get("case", "?")]
    if "dimension" in params:
        words.append(f"{params['dimension']}D")
    resolution = params.get("resolution")
    if isinstance(resolution, dict) and "particles_across" in resolution:
        words.append(f"{resolution['particles_across']} across")
    return " ".join(words)


def label(attrs: dict) -> str:
    """``<case> <d>D <n> across[, key=value ...]`` from a run's results attributes."""
    params = tomllib.loads(attrs.get("parameters") or "")
    return ", ".join([_spoken(attrs, params), *_differences(attrs, params)])


def label_from_file(attrs: dict, params: dict) -> str:
    """``label`` from the run's file alone, its stored ``--set`` overrides for the differences:
    for a reader that opens no case file a run names (the results service)."""
    return ", ".join([_spoken(attrs, params), *_stored_differences(attrs)])


def at_case_defaults(attrs: dict) -> bool:
    """Whether the run was made at its case file's own parameters and gates."""
    if attrs.get("gate_overrides"):
        return False
    ref = _case_file(attrs, {})
    if ref is None:
        return not tomllib.loads(attrs.get("overrides") or "").get("set")
    return ref.digest() == attrs.get("parameters_digest")
