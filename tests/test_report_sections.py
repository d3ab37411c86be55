"""REPORT's plant sections (impc_bench/results/plants_report.py): what they count is what the tables hold."""

from __future__ import annotations

import pandas as pd
import pytest

from impc_bench.results.plants_report import uncertainty_section
from impc_bench.study.claims import CLAIM_TEXT, CLAIMS


def test_the_uncertainty_shares_count_every_near_plant_for_scenario_1_and_the_run_ones_for_the_rest(tmp_path):
    """The Scenario-1 claims' share is over every plant within 2x the best misfit (the calibration's own margins,
    > 0 holds), the other claims' over the plants that ran every claim; plants beyond 2x are not counted."""
    rows = []
    for i, misfit in enumerate([10.0, 12.0, 15.0, 19.0, 25.0]):  # the last is beyond 2 x 10
        row = {"trial": i, "misfit": misfit}
        for claim in CLAIMS:
            row[f"claim_{claim}"] = 1.0 if i % 2 == 0 else -1.0  # holds on trials 0, 2, 4
        row.update({f"{c}_{k}": 1.0 for c in ("tdc", "impc") for k in ("rms_1", "rms_2", "rms_3", "J")})
        rows.append(row)
    pd.DataFrame(rows).to_csv(tmp_path / "calibration.csv", index=False)
    held = {f"holds_{claim}": [True, False] for claim in CLAIM_TEXT}
    pd.DataFrame(held).to_csv(tmp_path / "uncertainty.csv", index=False)
    lines: list[str] = []
    uncertainty_section(lines.append, tmp_path)
    text = "\n".join(lines)
    assert "| claim | all 4 plants (Scenario 1) | a sample of 2 (every claim) |" in text
    first = CLAIM_TEXT[next(iter(CLAIMS))]
    assert f"| {first} | 50 % (2 of 4) | 50 % (1 of 2; 9-91 %) |" in text  # trials 0 and 2 of the four near ones
    other = next(t for c, t in CLAIM_TEXT.items() if c not in CLAIMS)
    assert f"| {other} | - | 50 % (1 of 2; 9-91 %) |" in text


def test_the_uncertainty_sample_is_uniform_over_the_near_plants_and_seeded():
    """calibrate's part 6 runs every claim on a seeded uniform sample of the plants within 2x the best misfit (all
    of them when few), not on the best ones; the Wilson interval brackets the share and stays inside [0, 1]."""
    import numpy as np

    from impc_bench.study.calibration import uncertainty_sample, wilson_interval

    table = pd.DataFrame({"trial": range(200), "misfit": np.linspace(10.0, 40.0, 200)})  # near: misfit <= 20
    near = table[table["misfit"] <= 20.0]
    sample = uncertainty_sample(table, 24, seed=0)
    assert len(sample) == 24 and set(sample["trial"]) <= set(near["trial"])
    assert sample["trial"].is_monotonic_increasing
    assert uncertainty_sample(table, 24, seed=0).equals(sample) and not uncertainty_sample(table, 24, 1).equals(sample)
    assert sample["misfit"].max() > near["misfit"].quantile(0.5)  # not the best 24 (those end at 10.0 + 23 x 0.15)
    assert len(uncertainty_sample(table, 500)) == len(near)
    low, high = wilson_interval(12, 24)
    assert low < 0.5 < high and 0.0 < low and high < 1.0
    assert wilson_interval(0, 24)[0] == pytest.approx(0.0, abs=1e-12) and 0.0 < wilson_interval(0, 24)[1] < 0.2
    assert wilson_interval(24, 24)[1] == pytest.approx(1.0)


def test_the_uncertainty_section_says_all_when_every_near_plant_ran_every_claim(tmp_path):
    rows = [{"trial": i, "misfit": 10.0 + i, **{f"claim_{c}": 1.0 for c in CLAIMS},
             **{f"{c}_{k}": 1.0 for c in ("tdc", "impc") for k in ("rms_1", "rms_2", "rms_3", "J")}} for i in range(3)]
    pd.DataFrame(rows).to_csv(tmp_path / "calibration.csv", index=False)
    pd.DataFrame({f"holds_{claim}": [True, True, False] for claim in CLAIM_TEXT}).to_csv(
        tmp_path / "uncertainty.csv", index=False)
    lines: list[str] = []
    uncertainty_section(lines.append, tmp_path)
    text = "\n".join(lines)
    assert "| claim | all 3 plants (Scenario 1) | all 3 (every claim) |" in text
    assert "Every claim was run on every one of them" in text and "sample" not in text
