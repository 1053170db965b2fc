"""The request side that the local client (:mod:`sgp.client`) and the
remote one (:mod:`sgp.remote`) share: the packed structs of ``sgp._wire``,
writing samples into a request's bytes, a kind and an fk start from what
a caller passes, the requests in flight, and the default tag."""

from __future__ import annotations

import itertools
import os
import struct
from typing import Any, Sequence

from . import _wire
from ._wire import Kind, RequestHeader, ResponseHeader, SampleIn, SampleOut
from .errors import NothingInFlight

#: The most samples one request carries.
WINDOW = _wire.WINDOW

_IN = struct.Struct(SampleIn.FORMAT)
_HDR = struct.Struct(RequestHeader.FORMAT)
_OUT = struct.Struct(SampleOut.FORMAT)
_RHDR = struct.Struct(ResponseHeader.FORMAT)
_U64 = (1 << 64) - 1
_ZEROS6 = (0.0,) * 6
# The largest request and response payloads (a port's chunks hold WINDOW samples).
_IN_BYTES = SampleIn.SIZE * WINDOW
_OUT_BYTES = SampleOut.SIZE * WINDOW
_OUT_SIZE = SampleOut.SIZE


def _pack_samples(buf: Any, offset: int, samples: Sequence[Any]) -> None:
    """Writes ``samples`` (each (t, a, b, c); b or c None: zeros) as
    ``SampleIn`` structs into ``buf`` from byte ``offset`` on: the shared
    memory of a loan (the local client) or a query's bytes (the remote one).
    Raises ValueError naming the sample that is not (t, 6, 6, 6 numbers)."""
    pack = _IN.pack_into
    size = SampleIn.SIZE
    for k, s in enumerate(samples):
        if len(s) != 4:
            raise ValueError(f"sample {k}: expected (t, a, b, c), got {len(s)} items")
        t, a, b, c = s
        b = _ZEROS6 if b is None else b
        c = _ZEROS6 if c is None else c
        if len(a) != 6 or len(b) != 6 or len(c) != 6:
            raise ValueError(f"sample {k}: the three vectors need 6 numbers each, got {len(a)}, {len(b)}, {len(c)}")
        pack(buf, offset + k * size, t, *a, *b, *c)


_KIND_BY_NAME: dict[str, Kind] = {k.name.lower(): k for k in Kind}



def _kind(kind: Kind | int | str) -> Kind:
    """``kind`` as a :class:`Kind` (a Kind, its code or its name)."""
    if isinstance(kind, str):
        try:
            return _KIND_BY_NAME[kind.lower()]
        except KeyError:
            raise ValueError(f"unknown kind {kind!r}: inverse, forward, fk or cue") from None
    return Kind(kind)


def _fk_start(start: Any) -> tuple[int, Sequence[float]]:
    """The header flags and guess of an fk ``start``: ``'previous'``,
    ``'cold'`` or a pose of 6 numbers."""
    if isinstance(start, str):
        if start == "previous":
            return 0, _ZEROS6
        if start == "cold":
            return _wire.FLAG_FK_COLD, _ZEROS6
        raise ValueError(f"start must be 'previous', 'cold' or a pose of 6 numbers, got {start!r}")
    if start is None:
        return 0, _ZEROS6
    guess = tuple(start)
    if len(guess) != 6:
        raise ValueError(f"a start pose needs 6 numbers x, y, z, phi_x, phi_y, phi_z, got {len(guess)}")
    return _wire.FLAG_FK_GUESS, guess


_tags = itertools.count()


def take_in_flight(in_flight: list[Any], seq: int | None) -> Any:
    """Removes request ``seq`` (default: the oldest) from ``in_flight`` (a
    list of records with a ``seq``, oldest first) and returns it; the local
    and the remote client keep theirs so."""
    if not in_flight:
        raise NothingInFlight("no request in flight")
    if seq is None:
        return in_flight.pop(0)
    for k, f in enumerate(in_flight):
        if f.seq == seq:
            return in_flight.pop(k)
    raise NothingInFlight(f"request {seq} is not in flight")


def _default_tag() -> int:
    return ((os.getpid() & 0xFFFF_FFFF) << 32) | (next(_tags) & 0xFFFF_FFFF)


