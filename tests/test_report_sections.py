"""REPORT's plant sections (impc_bench/results/plants_report.py): what they count is what the tables hold."""

from __future__ import annotations

import pandas as pd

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
    assert "| claim | all 4 plants (Scenario 1) | the best 2 (every claim) |" in text
    first = CLAIM_TEXT[next(iter(CLAIMS))]
    assert f"| {first} | 50 % (2 of 4) | 50 % (1 of 2) |" in text  # trials 0 and 2 of the four near ones
    other = next(t for c, t in CLAIM_TEXT.items() if c not in CLAIMS)
    assert f"| {other} | - | 50 % (1 of 2) |" in text
