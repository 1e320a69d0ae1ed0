"""A control law that fails in flight, for the tests: the paper's law until t = 40 s, then it
raises at every update (tests/test_law_rig.py)."""

from __future__ import annotations

from typing import ClassVar

from obc.laws.cyclic_pursuit import CyclicPursuit

FAILS_FROM_S = 40.0


class RaisingLaw(CyclicPursuit):
    name: ClassVar[str] = "raising"

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        if inputs.time_s >= FAILS_FROM_S:
            raise ZeroDivisionError(f"a bug at t = {inputs.time_s:.1f} s")
        return super().update(inputs, params, state)
