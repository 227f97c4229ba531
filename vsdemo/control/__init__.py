"""Control: the law v = -lambda L-hat^+ e with its choices of L-hat, and the gains.

- ``laws.py``: the least-squares solve, the servo law (current / desired / mean
  interaction; true / desired / constant depths; continuous sequencing;
  saturation);
- ``gains.py``: constant and adaptive gains.
"""

from .gains import AdaptiveGain, ConstantGain
from .laws import ServoLaw, saturate, solve_least_squares

__all__ = ["AdaptiveGain", "ConstantGain", "ServoLaw", "saturate", "solve_least_squares"]
