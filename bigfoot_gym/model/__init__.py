"""Model description: the parameter set and its flat-array layout for compiled code.

Everything public lives in `bigfoot_gym.model.params` and is re-exported here under the same
names (its ``__all__``).
"""

from bigfoot_gym.model import params as _params
from bigfoot_gym.model.params import *  # noqa: F403  (the names of params.__all__)

__all__ = list(_params.__all__)
