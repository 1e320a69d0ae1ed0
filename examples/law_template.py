"""A control law for swarm-hils, to copy and fill in (docs/laws.md, "Writing one").

This template is a working law: every UAV loiters on a circle of radius ``TPL_RADIUS`` flown
open loop (course rate V_g / R, counter-clockwise) wherever it is. Replace the class's name,
``name``, ``summary``, the parameters and :meth:`TemplateLaw.update` with your own; keep the
rest. Check it with ``swarm law check law_template:TemplateLaw`` (this directory on
PYTHONPATH), then package it as ``examples/swarm-law-example`` is packaged.

The rules a law lives by (``swarm law check`` tests them):

- Pure: everything it knows comes in ``inputs`` (sim time, the own estimate, the target, the
  neighbours heard), ``params`` (the live values of its parameters) and ``state`` (what its
  previous update returned). No clock, no file, no socket, no random numbers, nothing kept on
  ``self`` or in module variables: the same call gives the same answer, so ``swarm replay``
  reproduces a flight bit for bit.
- State is immutable: return a new value (a frozen dataclass, a tuple, a float), never change
  the one you were given.
- Parameters: MAVLink names of at most 16 characters, upper case, with a prefix of your own
  (not the OBC's ``RAD_``/``TEL_`` or the autopilot's ``AP_`` names), a unit, a range that holds
  the default, and a one-line meaning. Read them at every update: a ground station may change
  them between two.
- Angles are rad, counter-clockwise from east; the lateral command is a course rate, rad/s,
  counter-clockwise positive; the mode is one of ``wire.modes.CUSTOM_MODE``.
- Sane without data: no target, no neighbour, data older than any timeout, zero ground speed.
  Answer finite numbers (hold the last command when there is nothing to steer by).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from obc.laws.base import LawBase, LawContext, LawInputs, LawOutput
from obc.params import ParamSpec
from wire.modes import HOLD, PURSUIT

MIN_GROUND_SPEED_MPS = 1.0  # slower: no ground course to steer, hold the last command


class TemplateLaw(LawBase):
    name: ClassVar[str] = "template"
    summary: ClassVar[str] = "an open-loop loiter circle of radius TPL_RADIUS (a template)"
    params: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("TPL_RADIUS", 100.0, "m", 20.0, 2000.0, "radius of the loiter circle"),
        ParamSpec("TPL_RATE_HZ", 5.0, "Hz", 0.5, 50.0, "update rate of the law"),
    )
    rate_param: ClassVar[str] = "TPL_RATE_HZ"  # the OBC runs update() at this rate of sim time

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int]:
        return frozenset()  # reads no neighbour's broadcast: the OBC decodes none

    def initial_state(self, ctx: LawContext) -> float:
        return 0.0  # the last course rate, rad/s: what hold flies

    def update(self, inputs: LawInputs, params: Mapping[str, float], state: float
               ) -> tuple[LawOutput, float]:
        speed = inputs.own.ground_speed_mps
        if speed < MIN_GROUND_SPEED_MPS:
            return LawOutput(HOLD, state), state
        course_rate = speed / params["TPL_RADIUS"]
        return LawOutput(PURSUIT, course_rate), course_rate
