"""Bad-input errors (the one class lives in `contraction.errors` so `dmp` can raise it too)."""

from contraction.errors import InputError


def warning_line(message) -> str:
    """One stderr line for a library warning (whose text may already say "cdmp: ")."""
    text = " ".join(str(message).split())
    return "cdmp: warning: " + (text[len("cdmp: "):] if text.startswith("cdmp: ") else text)


__all__ = ["InputError", "warning_line"]
