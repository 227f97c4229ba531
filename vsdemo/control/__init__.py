"""Control: the law ``q_dot = -lambda (L-hat J)^+ e`` and the pieces it is made of.

- ``laws.py``: the least-squares solve, the proportional law and its pieces
  (continuous sequencing, saturation, the secondary task);
- ``interaction.py``: the L-hat strategies (current, desired, mean, learned,
  Broyden) and the depths they use;
- ``gains.py``: constant and adaptive gains;
- ``estimation.py``: learning L-hat off-line, Broyden's update;
- ``reference.py``: the desired features s*(t).
"""

from .gains import AdaptiveGain, ConstantGain
from .interaction import (BroydenInteraction, CurrentInteraction, Depths, DesiredInteraction, LearnedInteraction,
                          MeanInteraction)
from .laws import ContinuousSequencing, ProportionalLaw, Saturation, SecondaryTask, saturate, solve_least_squares
from .reference import ConstantReference, ReferenceBase

__all__ = ["AdaptiveGain", "BroydenInteraction", "ConstantGain", "ConstantReference", "ContinuousSequencing",
           "CurrentInteraction", "Depths", "DesiredInteraction", "LearnedInteraction", "MeanInteraction",
           "ProportionalLaw", "ReferenceBase", "Saturation", "SecondaryTask", "saturate",
           "solve_least_squares"]
