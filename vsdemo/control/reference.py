"""References: the desired features s*(t) and their rate ds*/dt.

A reference is asked at each measurement for ``at(t) -> (s*, ds*/dt)``; the
error the law regulates is then ``e = s - s*(t)``. Every run so far regulates
to a constant reference (``ConstantReference``); a planned image path (the
helix of seed 003) and a moving target are other references with the same
call, and a feed-forward law uses ds*/dt. ``ReferenceBase`` gives the
protocol's defaults (a reference that moves and never says it has settled):
a reference states only what differs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from ..features.base import Array


class Reference(Protocol):
    """s*(t) and ds*/dt for the task's features."""

    #: False when ds*/dt is zero always (the loop then gives the law no rate to feed forward)
    moves: bool
    #: ``settled(t)``: has a planned reference arrived at time t? (a run cannot converge before); None when
    #: the reference says nothing of it
    settled: Callable[[float], bool] | None

    def at(self, t: float) -> tuple[Array, Array]: ...


class ReferenceBase:
    """The defaults of the Reference protocol: a reference that moves and never says it has settled."""

    moves = True
    settled: Callable[[float], bool] | None = None


@dataclass(frozen=True, eq=False)
class ConstantReference(ReferenceBase):
    """s*(t) = s*, ds*/dt = 0.

    >>> s_star, rate = ConstantReference(np.array([0.1, -0.2])).at(3.0)
    >>> s_star, rate
    (array([ 0.1, -0.2]), array([0., 0.]))
    """

    value: Array
    rate: Array = field(init=False)
    #: the law needs no feed-forward of ds*/dt
    moves = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", np.zeros_like(self.value))

    def at(self, t: float) -> tuple[Array, Array]:
        return self.value, self.rate
