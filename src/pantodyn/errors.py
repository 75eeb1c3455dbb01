"""Exceptions raised by pantodyn for invalid user input.

Every error a user can trigger with bad input is a :class:`ParameterError`: a one-line
message naming the parameter, the value given and the allowed range. The command line turns
it into ``pantodyn: error: <message>`` on stderr and exit code 2, without a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class ParameterError(ValueError):
    """Invalid input: names the parameter, the value and the allowed range (one line)."""


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the candidate closest to ``name``, or ``""``.

    Parameters
    ----------
    name : str
        What the user typed.
    candidates : iterable of str
        The valid names.
    """
    matches = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean '{matches[0]}'?)" if matches else ""


def reject_unknown(kind: str, given: Iterable[str], allowed: Iterable[str]) -> None:
    """Raise :class:`ParameterError` for the first key of ``given`` not in ``allowed``."""
    allowed = list(allowed)
    for key in given:
        if key not in allowed:
            raise ParameterError(
                f"unknown {kind} '{key}'{did_you_mean(key, allowed)}; "
                f"allowed: {', '.join(sorted(allowed))}"
            )
