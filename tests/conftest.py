from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from impc_bench.study.compose import register_configs
from impc_bench.util.paths import PACKAGE_ROOT

register_configs()


def make_cfg(*overrides: str):
    """The composed Hydra config exactly as the CLI would build it."""
    with initialize_config_dir(config_dir=str(PACKAGE_ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.fixture
def cfg():
    return make_cfg()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
