"""The exit codes of the Python command lines (``python -m sgp``, ``python -m
sgp.sweep``): those of ``sgp`` (``sgp_ipc::exit``, docs/cli.md); and how they
end on a failure (its message on stderr, its code returned from ``main``)."""

from __future__ import annotations

import sys

OK, INFEASIBLE, BAD_INPUT, RUNTIME = 0, 1, 2, 4


def fail(message: str, code: int) -> int:
    """Prints ``message`` on stderr; returns ``code``."""
    print(message, file=sys.stderr)
    return code
