"""Cumulative byte counts that travel as uint32 (the lockstep radio counts) and wrap.

The radio network counts the bytes it wrote to each radio port and read from it; the sim relays
those counts to the OBCs and back (:mod:`wire.hil`, :mod:`wire.feed`). Each side compares its
own count with the other's modulo 2^32, so a long run that wraps the counter still syncs: a
count has reached a target when it is at most half the counter's range past it.
"""

from __future__ import annotations

MODULUS = 0x1_0000_0000  # uint32


def add(count: int, n_bytes: int) -> int:
    """`count` after `n_bytes` more, modulo 2^32."""
    return (count + n_bytes) % MODULUS


def reached(count: int, target: int) -> bool:
    """Whether `count` has reached `target` (both modulo 2^32; wrap-around safe)."""
    return (count - target) % MODULUS < MODULUS // 2


def remaining(count: int, target: int) -> int:
    """Bytes still to come before `count` reaches `target` (0 .. 2^32 - 1)."""
    return (target - count) % MODULUS


def to_int32(count: int) -> int:
    """`count` modulo 2^32 as the int32 of the same bits (NAMED_VALUE_INT carries an int32)."""
    count %= MODULUS
    return count - MODULUS if count >= MODULUS // 2 else count


def from_int32(value: int) -> int:
    """The count an int32 of :func:`to_int32` carries (0 .. 2^32 - 1)."""
    return value % MODULUS
