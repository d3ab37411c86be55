"""Config values as numpy arrays, fast."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_floats(value: Any) -> np.ndarray:
    """``np.asarray(value, float)`` for a scalar, a sequence or an OmegaConf ListConfig. A ListConfig goes
    through ``list`` first: numpy probes it for ``__array__`` and the other array protocols, and each probe
    raises through OmegaConf's error formatting (about 0.3 ms per list, per episode, in the batch engine)."""
    if isinstance(value, (int, float, np.ndarray, np.generic)):
        return np.asarray(value, float)
    try:
        items = list(value)
    except TypeError:
        return np.asarray(value, float)
    return np.asarray(items, float)
