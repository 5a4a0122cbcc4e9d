"""Bad-input errors shared by every layer (it sits at the bottom so all may import it)."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input. ``str(err)`` is the single line the CLI prints (exit 2).

    Parameters
    ----------
    source : str
        File (or argument) the bad value came from.
    field : str
        Dotted path to the field inside it (e.g. ``plan.sequence[1].weight``), or "".
    expected : str
        What was expected, ideally with what was found.
    """

    def __init__(self, source, field: str, expected: str):
        self.source, self.field, self.expected = str(source), field, expected
        where = f"{self.source}: {field}" if field else self.source
        # one line whatever a user-supplied name or value holds (newlines in a path)
        line = f"{where}: {expected}"
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in line))


class PreconditionError(InputError):
    """A well-formed value that violates a precondition of a combination theorem
    (a negative weight, a non-rotation, windows out of order, unshared gains).

    `cdmp verify` answers "not certified: <which, what>" (exit 1); commands that
    only consume the input (`cdmp rollout`) refuse it as bad input (exit 2).
    """


class BeyondRange(ArithmeticError, ValueError):
    """A number of a proof is beyond what cdmp can state or bound (it would overflow a
    float: weights of 1e300, alpha_s = 300 ...). A proof that meets one is "not
    certified" with this reason, never a crash and never a rounded claim."""
