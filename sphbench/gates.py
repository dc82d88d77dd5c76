"""Gate verdicts: a case's ``[gates]`` bounds evaluated on a run's metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GateResult:
    metric: str
    value: float
    bound: str        # e.g. "<= 0.03"
    passed: bool
    margin: float     # relative distance to the bound; negative when breached
    overridden: bool = False  # the bound came from a --set, not from the case file
    reported: bool = False    # the case file says: judge and show, but never fail a gate run on it

    @property
    def breached(self) -> bool:
        """Fails the run: a bound that does not hold, on a gate that is not only reported."""
        return not self.passed and not self.reported

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL (reported)" if self.reported else "FAIL"

    def line(self) -> str:
        return (f"{self.metric} = {self.value:.4g} (bound {self.bound}{', overridden' if self.overridden else ''}): "
                f"{self.verdict}, margin {self.margin:+.1%}")


BOUND_KINDS = ("max", "min", "within")


def bound_kind(spec: dict) -> str:
    """Which of ``BOUND_KINDS`` a gate's table holds."""
    return next(k for k in BOUND_KINDS if k in spec)


def bound_text(spec: dict) -> str:
    """A gate's bound as the verdicts print it: ``<= b``, ``>= b``, ``in [lo, hi]``."""
    kind = bound_kind(spec)
    b = spec[kind]
    return f"<= {b:g}" if kind == "max" else f">= {b:g}" if kind == "min" else f"in [{b[0]:g}, {b[1]:g}]"


# [gates] tables that hold other gates than a bound on one metric (evaluate_relative; series_gates;
# convergence_gates)
NOT_METRIC_GATES = ("baseline", "series", "convergence")


def metric_gates(gates: dict) -> dict:
    """The bounds of ``gates`` that each judge one metric, by metric."""
    return {k: v for k, v in gates.items() if k not in NOT_METRIC_GATES}


def _rel(x: float, ref: float) -> float:
    return x / abs(ref) if ref else x


def _never(name: str) -> bool:
    return False


def evaluate(gates: dict, metrics: dict[str, float], overridden=_never) -> list[GateResult]:
    """One result per absolute gate (``baseline`` and ``series`` are skipped: see
    ``evaluate_relative`` and ``series_gates``);
    a missing or non-finite metric fails its gate. ``overridden(name)``: the bound came from
    a ``--set``."""
    out = []
    for metric, spec in metric_gates(gates).items():
        value = float(metrics.get(metric, math.nan))
        kind = bound_kind(spec)
        b = spec[kind]
        if kind == "max":
            margin = _rel(b - value, b)
        elif kind == "min":
            margin = _rel(value - b, b)
        else:
            lo, hi = b
            margin = min(value - lo, hi - value) / (abs(hi - lo) or 1.0)
        bound = bound_text(spec)
        passed = math.isfinite(value) and margin >= 0
        out.append(GateResult(metric, value, bound, passed, margin if math.isfinite(margin) else -math.inf,
                              overridden(metric), bool(spec.get("reported", False))))
    return out


def evaluate_relative(spec: dict[str, str], values: dict[str, float], base: dict[str, float],
                      overridden=_never) -> list[GateResult]:
    """Gates against a baseline run: '+N%' may not grow more than N %, '-N%' may not drop more."""
    out = []
    for metric, rule in spec.items():
        value, ref = float(values.get(metric, math.nan)), float(base.get(metric, math.nan))
        pct = float(rule[1:-1]) / 100.0
        if rule[0] == "+":
            b = ref * (1 + pct)
            bound, margin = f"<= {b:.4g} (baseline {ref:.4g} {rule})", _rel(b - value, b)
        else:
            b = ref * (1 - pct)
            bound, margin = f">= {b:.4g} (baseline {ref:.4g} {rule})", _rel(value - b, b)
        passed = math.isfinite(value) and math.isfinite(ref) and margin >= 0
        name = f"{metric} vs baseline"
        out.append(GateResult(name, value, bound, passed, margin if math.isfinite(margin) else -math.inf,
                              overridden(name)))
    return out
