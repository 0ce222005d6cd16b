"""Elementwise maths that runs on Python floats or on numpy arrays with the same code.

The plant and controller step functions are written once against an ``Ops`` namespace, so the
single-run path (plain floats, fastest for one run) and the batch path (numpy arrays of N
independent runs) execute the same arithmetic in the same order. Branches are expressed with
``select``/``clip``/``sgn`` so that they vectorise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ARRAY_OPS", "SCALAR_OPS", "Ops"]


@dataclass(frozen=True)
class Ops:
    """Elementwise functions for one numeric kind (float or ndarray)."""

    sqrt: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    log: Callable[[Any], Any]
    """Natural logarithm (of positive values)."""
    tanh: Callable[[Any], Any]
    atan: Callable[[Any], Any]
    maximum: Callable[[Any, Any], Any]
    minimum: Callable[[Any, Any], Any]
    select: Callable[[Any, Any, Any], Any]
    """``select(cond, a, b)``: a where cond else b."""
    sgn: Callable[[Any], Any]
    """Sign with sgn(0) = +1 (a valve at exactly zero is treated as opening to chamber A)."""
    abs: Callable[[Any], Any]
    rint: Callable[[Any], Any]
    """Round half to even, as a float."""
    isfinite: Callable[[Any], Any]


def _scalar_select(cond: bool, a: float, b: float) -> float:
    return a if cond else b


def _scalar_sgn(x: float) -> float:
    return 1.0 if x >= 0.0 else -1.0


def _array_sgn(x: Any) -> Any:
    return np.where(x >= 0.0, 1.0, -1.0)


SCALAR_OPS = Ops(
    sqrt=math.sqrt,
    exp=math.exp,
    log=math.log,
    tanh=math.tanh,
    atan=math.atan,
    maximum=max,
    minimum=min,
    select=_scalar_select,
    sgn=_scalar_sgn,
    abs=abs,
    rint=lambda x: float(round(x)),
    isfinite=math.isfinite,
)

ARRAY_OPS = Ops(
    sqrt=np.sqrt,
    exp=np.exp,
    log=np.log,
    tanh=np.tanh,
    atan=np.arctan,
    maximum=np.maximum,
    minimum=np.minimum,
    select=np.where,
    sgn=_array_sgn,
    abs=np.abs,
    rint=np.rint,
    isfinite=np.isfinite,
)
