from __future__ import annotations

import numpy as np
import pytest

from impc_bench.study.compose import make_cfg, register_configs

register_configs()

__all__ = ["make_cfg"]  # the tests' `from conftest import make_cfg`: the configuration as the CLI builds it


@pytest.fixture
def cfg():
    return make_cfg()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
