"""The arithmetic a law's formulas are written over: Python floats or numpy arrays.

A formula written once against an :class:`Ops` (``+ - * /`` and comparisons are the operands'
own) runs on one UAV with :data:`SCALAR` (plain :mod:`math`, what the OBC calls at every
update) and on arrays of runs x UAVs with :func:`array_ops` (the sweeps' batch path). numpy is
imported only when :func:`array_ops` is called, so an OBC that flies one UAV never loads it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

Fn = Callable[..., Any]
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class Ops:
    sqrt: Fn
    sin: Fn
    cos: Fn
    atan2: Fn
    maximum: Fn  # element-wise max of two
    where: Fn  # where(condition, if_true, if_false), element-wise
    rint: Fn  # nearest whole number, halves to even


def _pick(condition: bool, if_true: Any, if_false: Any) -> Any:
    return if_true if condition else if_false


SCALAR = Ops(math.sqrt, math.sin, math.cos, math.atan2, max, _pick, round)


def array_ops() -> Ops:
    """The numpy operations, element-wise over arrays of any shape.

    Returns
    -------
    An :class:`Ops` of numpy's ufuncs.
    """
    import numpy as np

    return Ops(np.sqrt, np.sin, np.cos, np.arctan2, np.maximum, np.where, np.rint)


def wrap_pi(ops: Ops, angle_rad: Any) -> Any:
    """`angle_rad` mapped to [-pi, pi] (an odd multiple of pi lands on either end).

    Parameters
    ----------
    ops
        :data:`SCALAR` or :func:`array_ops`.
    angle_rad
        Any angle, rad (float or array).

    Returns
    -------
    The same angle in [-pi, pi] rad.
    """
    return angle_rad - TWO_PI * ops.rint(angle_rad / TWO_PI)
