"""The design limits of a platform (its file's ``[limits]``) on arrays: which
limits each solved sample breaks, as the bits of a uint32 array (the daemon's
``warnings``, ``docs/wire.md``).

>>> warnings, status = sgp.limits.check(model, x, xd, xdd)     # doctest: +SKIP
>>> sgp.limits.names(warnings[0])                               # doctest: +SKIP
['force_limit']
"""

from __future__ import annotations

from ._sgp import LIMIT_BITS as _LIMIT_BITS
from ._sgp import check_limits as check

__all__ = ["BITS", "check", "names"]

#: Each limit's name and bit: ``force_limit`` 1, ``speed_limit`` 2,
#: ``universal_joint_limit`` 4, ``spherical_joint_limit`` 8, ``limb_collision`` 16.
BITS: dict[str, int] = dict(_LIMIT_BITS)


def names(bits: int) -> list[str]:
    """The names of the limits whose bits are set in ``bits``, in check order."""
    return [name for name, bit in BITS.items() if int(bits) & bit]
