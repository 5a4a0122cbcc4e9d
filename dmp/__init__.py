"""Discrete and rhythmic Dynamic Movement Primitives built as CasADi systems.

Paper: "Combining Movement Primitives with Contraction Theory" (Nah, Lachner,
Hogan, Slotine; arXiv 2501.09198), Sections III-IV. See docs/dmp.md for the
equations and the places where we chose a reading of the paper.
"""

from dmp.combine import Modulated, Parallel, Sequence, parallel, rotation_2d, sequence, window
from dmp.compose import DMPSystem, build
from dmp.integrate import Trajectory
from dmp.learn import learn
from dmp.primitive import Primitive
from dmp.run import UncertifiedError, UncertifiedWarning, rollout
from dmp.runner import Runner

__all__ = ["DMPSystem", "Modulated", "Parallel", "Primitive", "Runner", "Sequence",
           "Trajectory", "UncertifiedError", "UncertifiedWarning", "build", "learn", "parallel",
           "rollout", "rotation_2d", "sequence", "window"]
