"""Control laws each broken in one way, for the conformance checks' tests
(tests/test_lawcheck.py): the paper's law with one fault each."""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from time import perf_counter
from typing import ClassVar

from obc.laws.cyclic_pursuit import CyclicPursuit
from obc.params import ParamSpec

_CALLS = itertools.count()  # kept between calls and between instances: the flaw itself


class ReadsTheClock(CyclicPursuit):
    """Times its own updates: the answer is right, but the law reads a clock."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        started = time.monotonic()
        answer = super().update(inputs, params, state)
        del started
        return answer


class ReadsTheClockByName(CyclicPursuit):
    """The same, with the clock imported by name (``from time import perf_counter``)."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        started = perf_counter()
        answer = super().update(inputs, params, state)
        del started
        return answer


class DiffersRunToRun(CyclicPursuit):
    """Keeps a count outside its state: the same inputs give another answer each time."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, state = super().update(inputs, params, state)
        return dataclasses.replace(out, course_rate_radps=out.course_rate_radps
                                   + 1e-9 * next(_CALLS)), state


class NanWithoutData(CyclicPursuit):
    """Divides by the number of things it heard: NaN when it heard nothing."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, state = super().update(inputs, params, state)
        if inputs.target.bearing_rad is None and not inputs.neighbours:
            return dataclasses.replace(out, course_rate_radps=math.nan), state
        return out, state


class ClashingName(CyclicPursuit):
    """Declares a parameter of the OBC's own as its own."""

    params: ClassVar[tuple[ParamSpec, ...]] = (
        *CyclicPursuit.params,
        ParamSpec("RAD_BCAST_HZ", 2.0, "Hz", 0.1, 20.0, "its own broadcast rate"))


class LowerCaseName(CyclicPursuit):
    """A name MAVProxy cannot set (it upper-cases what it sends)."""

    params: ClassVar[tuple[ParamSpec, ...]] = (
        *CyclicPursuit.params, ParamSpec("pur_extra", 1.0, "", 0.0, 2.0, "a lower-case name"))


class TooFast(CyclicPursuit):
    """An update rate beyond the OBC's sensor frames."""

    params: ClassVar[tuple[ParamSpec, ...]] = tuple(
        dataclasses.replace(s, hi=200.0) if s.name == "PUR_RATE_HZ" else s
        for s in CyclicPursuit.params)


class ChangesItsState(CyclicPursuit):
    """Appends to the state it was given instead of returning a new one."""

    def initial_state(self, ctx):  # type: ignore[no-untyped-def]
        return [None]

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, held = super().update(inputs, params, state[-1])
        state.append(held)
        return out, state


class Unbounded(CyclicPursuit):
    """Turns ten times harder than it may."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, state = super().update(inputs, params, state)
        return dataclasses.replace(out, course_rate_radps=10.0 * out.course_rate_radps), state


class UnknownMode(CyclicPursuit):
    """Reports a mode the ground stations cannot show."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, state = super().update(inputs, params, state)
        return dataclasses.replace(out, mode="loiter"), state


class BigPayload(CyclicPursuit):
    """Broadcasts more numbers than a TUNNEL message holds."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        out, state = super().update(inputs, params, state)
        return dataclasses.replace(out, payload=(0.0,) * 16), state


class TrustsStaleData(CyclicPursuit):
    """Steers by whatever it heard last, however old."""

    def update(self, inputs, params, state):  # type: ignore[no-untyped-def]
        fresh = dataclasses.replace(
            inputs, neighbours=tuple(dataclasses.replace(nb, age_s=0.0)
                                     for nb in inputs.neighbours))
        return super().update(fresh, params, state)

