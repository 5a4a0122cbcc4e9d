"""Branch and bound over boxes: the smallest rigorous cell bound of a rate.

A *cell evaluator* maps a box (lower, upper) to ``(bound, sampled, point)``:
a rigorous lower bound of the rate over the box (a Fraction, or None when no
bound could be proven there), the rate sampled at one point of the box and
that point. `min_rate_over_box` refines the worst cells until the proven
minimum is within `tol` of the sampled minimum, a target is proven, or the
budget of cell evaluations is spent.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

CellEval = Callable[[np.ndarray, np.ndarray], tuple[Fraction | None, float, np.ndarray]]


@dataclass
class RateBound:
    """Outcome of `min_rate_over_box`.

    Attributes
    ----------
    bound : Fraction or None
        Rigorous lower bound of the rate over the whole box (None: some cell
        could not be bounded).
    sampled : float
        Smallest sampled rate seen (evidence, not proof).
    worst_point : ndarray, shape (n,)
        Where `sampled` was seen.
    n_cells : int
        Leaf cells of the final partition.
    n_evals : int
        Cell evaluations spent.
    exhausted : bool
        True if the budget ran out before the stopping rule was met.
    failed_cell : tuple of ndarray or None
        A leaf cell without a bound (if any).
    """

    bound: Fraction | None
    sampled: float
    worst_point: np.ndarray
    n_cells: int
    n_evals: int
    exhausted: bool
    failed_cell: tuple | None = None
    leaves: list = field(default_factory=list, repr=False)


def _key(bound: Fraction | None) -> float:
    return -np.inf if bound is None else float(bound)


def _split(lo: np.ndarray, hi: np.ndarray, scale: np.ndarray, hint: int | None = None):
    """Bisect along the widest coordinate relative to `scale`, or along `hint` (the
    coordinate the evaluator blames for the width) unless that side is already 8 times
    narrower than the widest (so that no cell grows needle-thin)."""
    rel = (hi - lo) / scale
    k = int(np.argmax(rel))
    if hint is not None and 0 <= hint < rel.size and rel[hint] * 8 >= rel[k] > 0:
        k = int(hint)
    mid = (lo[k] + hi[k]) / 2
    hi1, lo2 = hi.copy(), lo.copy()
    hi1[k] = lo2[k] = mid
    return (lo, hi1), (lo2, hi)


def min_rate_over_box(cell_eval: CellEval, lower, upper, *, tol: float = 0.02,
                      target: float | None = None, budget: int = 4096,
                      initial_splits: int = 0, progress=None,
                      min_width: float = 1e-9, relevant=None) -> RateBound:
    """Rigorous minimum of a rate over a box by adaptive bisection.

    Parameters
    ----------
    cell_eval : callable (lower (n,), upper (n,)) -> (bound, sampled, point)
    lower, upper : array_like, shape (n,)
    tol : float
        Stop when ``sampled_min - bound <= tol * |sampled_min|``.
    target : float, optional
        Also stop as soon as the proven bound reaches `target`.
    budget : int
        Maximal number of cell evaluations.
    initial_splits : int
        Uniform bisections (along the widest side) before adapting.
    progress : callable (done, total, message), optional
    min_width : float
        Cells narrower than this fraction of the box are not split further.
    relevant : array_like of bool, shape (n,), optional
        Coordinates the rate's graphs depend on; the others are never split
        (splitting them cannot tighten anything). Default: all.

    Returns
    -------
    RateBound
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    scale = np.where(upper > lower, upper - lower, 1.0)
    if relevant is not None:
        rel = np.asarray(relevant, bool)
        if rel.any():
            scale = np.where(rel, scale, np.inf)  # width / inf = 0: never the widest
    cells = [(lower, upper)]
    for _ in range(initial_splits):
        cells = [c for lo, hi in cells for c in _split(lo, hi, scale)]
    heap, n_evals, count = [], 0, 0
    sampled, worst = np.inf, (lower + upper) / 2

    hint_of = getattr(cell_eval, "split_hint", None)

    def push(lo, hi):
        nonlocal n_evals, sampled, worst, count
        b, s, p = cell_eval(lo, hi)
        hint = hint_of() if hint_of is not None else None
        n_evals += 1
        # a point where the float graph is not finite (e.g. underflow to 0/0) is no
        # evidence; it must not end the refinement as if the rate were -inf there
        if np.isfinite(s) and (s < sampled or not np.isfinite(sampled)):
            sampled, worst = s, np.asarray(p, float)
        count += 1
        heapq.heappush(heap, (_key(b), count, b, lo, hi, hint))

    for lo, hi in cells:
        push(lo, hi)
    exhausted = False
    while True:
        kb, _, b, lo, hi, hint = heap[0]
        if progress is not None and (n_evals % 16 < 2 or n_evals < 4):
            progress(n_evals, budget, f"{len(heap)} cells, bound {kb:.6g}, sampled {sampled:.6g}")
        if b is not None:
            if target is not None and b >= Fraction(target):
                break
            if np.isfinite(sampled) and sampled - kb <= tol * abs(sampled) + 1e-12:
                break
        if n_evals + 2 > budget:
            exhausted = True
            break
        if np.max((hi - lo) / scale) < min_width:
            exhausted = True
            break
        heapq.heappop(heap)
        for c in _split(lo, hi, scale, hint):
            push(*c)
    # the heap is ordered by float keys; the reported bound is the EXACT minimum
    bounds = [e[2] for e in heap]
    failed = next(((e[3], e[4]) for e in heap if e[2] is None), None)
    b = None if failed is not None else min(bounds)
    return RateBound(b, float(sampled), worst, len(heap), n_evals, exhausted, failed,
                     leaves=[(e[3], e[4], e[2]) for e in heap])


def prove_on_box(pred: Callable[[np.ndarray, np.ndarray], bool], lower, upper, *,
                 budget: int = 1024, scale=None,
                 refute: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                 ) -> tuple[bool, int, tuple | None]:
    """Prove a cell predicate on a whole box by bisecting cells where it fails.

    Parameters
    ----------
    pred : callable (lower (n,), upper (n,)) -> bool
        Must be rigorous: True only if the property holds on the whole cell.
    lower, upper : array_like, shape (n,)
    budget : int
        Maximal number of predicate evaluations.
    refute : callable (lower, upper) -> bool, optional
        Cheap evidence that the property fails on a cell (stops the search early;
        the answer is then "not proven", as it would be after the budget).

    Returns
    -------
    (ok, n_evals, failed_cell)
        failed_cell is a (lower, upper) pair that could not be proven, or None.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if scale is None:
        scale = np.where(upper > lower, upper - lower, 1.0)
    stack, n_evals = [(lower, upper)], 0
    while stack:
        lo, hi = stack.pop()
        n_evals += 1
        if pred(lo, hi):
            continue
        if refute is not None and refute(lo, hi):
            return False, n_evals, (lo, hi)
        if n_evals + 2 > budget or np.max((hi - lo) / scale) < 1e-9:
            return False, n_evals, (lo, hi)
        stack.extend(_split(lo, hi, scale))
    return True, n_evals, None
