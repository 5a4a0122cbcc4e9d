"""What a DMP certificate should prove (solver-free, shared by search and checker)."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction


@dataclass(frozen=True)
class Options:
    """What to prove.

    cond_bound : bound on cond(M) of the transformation system's metric (the
        overshoot bound is sqrt(cond)); its rate approaches alpha_z/(2 tau) as the
        bound grows (critically damped, a Jordan block: docs/certify.md).
    annulus : (r_in, r_out) as fractions of gamma for rhythmic phases.
    rate_fraction : the combined rate as a fraction of min(part rates).
    """

    cond_bound: float = 1e4
    annulus: tuple[float, float] = (0.8, 1.5)
    rate_fraction: Fraction = Fraction(9, 10)
    coupling_cells: int = 500


def annulus_of(annulus, gamma: float) -> list[float]:
    """The oscillator annulus ``[r_in, r_out]`` of `annulus` (fractions of gamma)."""
    a_in, a_out = annulus
    return [a_in * gamma, a_out * gamma]
