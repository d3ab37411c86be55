"""The claims about any controller (issue 28, part 4; impc_bench/results/claims.py): paired log ratios over the
test references, bootstrap intervals that stay positive, Holm's correction."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from impc_bench.results import claims


def _tests(ratio: dict[str, float], noise: float = 0.05, references: int = 8, seed: int = 0) -> pd.DataFrame:
    """A tests table: on each reference, each controller's metrics are the reference's difficulty times its
    factor (``ratio``) times a little noise, so focus/other = ratio[focus]/ratio[other] up to the noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for r in range(references):
        difficulty = rng.uniform(0.5, 2.0)  # what pairing removes: references differ far more than controllers
        for controller, factor in ratio.items():
            value = difficulty * factor * np.exp(rng.normal(0, noise))
            rows.append({"robot": "default", "controller": controller, "sensing": "s", "reference": f"ref{r}",
                         "pick": True, "trial": 0, "cost_J": value, "rms_error_mean_deg": value,
                         "rms_delta_u_mean": value})
    return pd.DataFrame(rows)


def test_holm_by_hand():
    # p = (0.01, 0.04, 0.03, 0.005): sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 with the running maximum
    assert claims.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])


def test_a_controller_at_half_the_others_cost_is_better_with_a_positive_interval_around_one_half():
    table = claims.claims_table(_tests({"mine": 0.5, "tdc": 1.0, "impc": 1.0}), "mine")
    rows = table[table["against"] == "tdc"]
    assert (rows["ratio"].between(0.45, 0.55)).all() and (rows["ratio_low"] > 0).all()
    assert (rows["ratio_low"] <= rows["ratio"]).all() and (rows["ratio"] <= rows["ratio_high"]).all()
    assert set(rows["verdict"]) == {"better"}
    assert len(table) == 3 * 3  # 3 metrics x (2 others + the best built-in)
    assert table["against"].str.startswith("best built-in").sum() == 3


def test_equal_controllers_are_no_significant_difference_and_pairing_removes_the_references_spread():
    table = claims.claims_table(_tests({"mine": 1.0, "tdc": 1.0}), "mine")
    assert set(table["verdict"]) == {"no significant difference"}
    # unpaired, the references' spread (0.5 to 2) would swamp a 10 % difference; paired, it is found
    better = claims.claims_table(_tests({"mine": 0.9, "tdc": 1.0}, noise=0.01), "mine")
    assert set(better["verdict"]) == {"better"}


def test_holm_makes_a_single_borderline_win_insignificant_in_a_large_family():
    d = np.array([-0.2, 0.1, -0.3, 0.05, -0.25, 0.02])  # mostly lower, not always
    low, high, p = claims.bootstrap_mean(d)
    assert low < d.mean() < high
    assert claims.holm([p] + [0.5] * 30)[0] >= p


def test_an_absent_focus_is_refused_naming_the_controllers_there():
    with pytest.raises(ValueError, match="expected one of impc, tdc"):
        claims.claims_table(_tests({"tdc": 1.0, "impc": 1.0}), "nosuch")


def test_the_interval_narrows_with_more_references():
    tests = _tests({"mine": 0.7, "tdc": 1.0}, noise=0.2, references=12, seed=3)
    widths = claims.interval_width_by_count(tests, "mine", "tdc", counts=(4, 12))
    assert widths.set_index("references")["log_width"][12] < widths.set_index("references")["log_width"][4]
