"""In-memory certificate: what was claimed, what was proven, and how."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from fractions import Fraction
from typing import Any

from contraction.exact import to_float

CERTIFIED = "certified"
NOT_CERTIFIED = "not certified"
REFUTED = "refuted"  # a claimed rate/metric is shown false (a counterexample point)

PROPERTIES = ("contraction", "transverse_contraction")


@dataclass
class Certificate:
    """Result of a verification attempt.

    Only ``status == "certified"`` means proven over the whole region; every
    other status carries a `reason`. Sampled evidence may be attached but is
    labelled as such and never changes the status.

    Attributes
    ----------
    property : {"contraction", "transverse_contraction"}
    status : {"certified", "not certified", "refuted"}
    rate : Fraction or None
        Proven contraction rate lambda (a rigorous lower bound).
    metric : list of list of (Fraction or str) or None
        Exact metric entries: rationals for constant metrics, expression strings
        (in the system's state names) for state-dependent ones.
    region : dict
        The region the claim covers (``Box.to_dict()`` form).
    cond : float or None
        Condition number of M over the region (overshoot bound sqrt(cond)).
    method : str
        How it was proven ("constant-lmi", "sos", "given-metric", "theorem:<name>").
    checks : list of str
        Human-readable list of the checks made (e.g. "exact LDL^T of M",
        "interval check of the LMI on 64 cells", "forward invariance of box").
    timings : dict of str -> float
        Seconds per phase.
    reason : str or None
        Why it is not certified.
    worst_point : list of float or None
        Sampled state where the condition is worst (for failures).
    sampled_rate : float or None
        Best rate seen at sample points (evidence only, labelled "sampled").
    claim_rate : Fraction or None
        The rate the user claimed, if any; `claim_holds` says whether it was proven.
    children : list of Certificate
        Sub-certificates (composition theorems).
    extra : dict
        Method-specific data (scaling, Gram matrices, hashes).
    """

    property: str
    status: str
    region: dict
    rate: Fraction | None = None
    metric: list | None = None
    cond: float | None = None
    method: str = ""
    checks: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    reason: str | None = None
    worst_point: list[float] | None = None
    sampled_rate: float | None = None
    claim_rate: Fraction | None = None
    claim_holds: bool | None = None
    children: list[Certificate] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.property not in PROPERTIES:
            raise ValueError(f"unknown property {self.property!r}")
        if self.status not in (CERTIFIED, NOT_CERTIFIED, REFUTED):
            raise ValueError(f"unknown status {self.status!r}")
        if self.status == CERTIFIED and self.rate is None:
            raise ValueError("a certified certificate needs a rate")
        if self.status != CERTIFIED and not self.reason:
            raise ValueError("a certificate that is not certified needs a reason")

    @property
    def certified(self) -> bool:
        return self.status == CERTIFIED

    def to_json(self) -> dict:
        """JSON-ready dict; exact rationals become "p/q" strings beside floats."""

        def conv(v):
            if isinstance(v, Fraction):  # the float is for reading (null beyond its range)
                return {"exact": f"{v.numerator}/{v.denominator}", "float": to_float(v)}
            if isinstance(v, Certificate):
                return v.to_json()
            if isinstance(v, dict):
                return {k: conv(w) for k, w in v.items()}
            if isinstance(v, list | tuple):
                return [conv(w) for w in v]
            return v

        d = {k: getattr(self, k) for k in asdict(self) if k != "children"}
        d = conv(d)
        d["children"] = [c.to_json() for c in self.children]
        return d
