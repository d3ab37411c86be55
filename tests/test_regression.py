"""CI regression of J (eq. 39): full-length runs checked against conf/regression.yaml."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml
from conftest import make_cfg

from impc_bench.study import regress
from impc_bench.study.aggregate import flatten
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

pytestmark = pytest.mark.default_plant  # the product's plant: these check its numerics (conftest.py)


def _rows(*overrides: str) -> list[dict]:
    """The runs as summary.json records them (config included: regress pins the setup and the parameters)."""
    from impc_bench.results.run_files import finished_summary

    cfg = make_cfg(*overrides)
    return [flatten(finished_summary(run_episode(cfg, spec), cfg)) for spec in resolve_runs(cfg)]


@pytest.fixture(scope="module")
def full_runs() -> pd.DataFrame:
    """Every thresholded run at full length, through the batch engine (each episode its single run's numbers,
    tests/test_engine.py; one thread: the suite's workers already use the cores)."""
    from impc_bench.results.run_files import finished_summary
    from impc_bench.study.episode import run_batch

    items = []
    for overrides in (("scenario='1'",), ("scenario='2'",), ("scenario='5'",), ("scenario=ts_sweep",),
                      # every other robot's Scenario 1 (conf/robot/; the thresholds name them by `robot`)
                      ("robot=planar2", "scenario='1'"), ("robot=panda7", "scenario='1'")):
        cfg = make_cfg(*overrides)
        items += [(cfg, spec) for spec in resolve_runs(cfg)]
    results = run_batch(items, threads=1)
    return pd.DataFrame([flatten(finished_summary(result, cfg)) for (cfg, _), result in zip(items, results)])


def test_thresholds_cover_every_robots_scenario_1():
    thresholds = yaml.safe_load(regress.DEFAULT_THRESHOLDS.read_text())
    covered = {(e.get("robot", regress.PAPER_ROBOT), e["controller"]) for e in thresholds["runs"]
               if e["scenario"] == "1"}
    assert covered == {(r, c) for r in ("arm3dof", "planar2", "panda7") for c in ("impc", "tdc", "tsmc")}


def test_check_selects_the_entrys_robot():
    entry = {"robot": "panda7", "scenario": "1", "controller": "tdc", "cost_J": 1.0, "rms_error_deg": [1.0] * 7}
    base = {"scenario": "1", "variant": "main", "controller": "tdc", "diverged": False, "completed": True,
            **{f"rms_error_deg_{j}": 0.1 for j in range(1, 8)}}
    runs = pd.DataFrame([{**base, "robot": "arm3dof", "cost_J": 5.0}, {**base, "robot": "panda7", "cost_J": 0.5}])
    assert regress.check(runs, {"runs": [entry]}) == []  # the paper arm's worse J is not the Panda's
    broken = regress.check(runs[runs["robot"] == "arm3dof"], {"runs": [entry]})
    assert broken and broken[0][2] == "missing" and broken[0][0].startswith("panda7:")


@pytest.mark.slow
def test_full_length_runs_meet_thresholds(full_runs):
    thresholds = yaml.safe_load(regress.DEFAULT_THRESHOLDS.read_text())
    broken = regress.check(full_runs, thresholds)
    assert not broken, "\n".join(" | ".join(b) for b in broken)


def test_check_reports_a_regression():
    thresholds = yaml.safe_load(regress.DEFAULT_THRESHOLDS.read_text())
    entry = thresholds["runs"][0]
    row = {"scenario": entry["scenario"], "variant": "main", "controller": entry["controller"], "diverged": False,
           "completed": True, "duration": entry["duration"], "ts": entry["ts"],
           **({"horizon": entry["horizon"]} if "horizon" in entry else {}),
           "cost_J": 2 * entry["cost_J"], **{f"rms_error_deg_{j}": 0.0 for j in (1, 2, 3)}}
    broken = regress.check(pd.DataFrame([row]), {"runs": [entry]})
    assert len(broken) == 1 and "cost_J" in broken[0][0]
    row["cost_J"] = 0.5 * entry["cost_J"]
    assert regress.check(pd.DataFrame([row]), {"runs": [entry]}) == []


def test_regress_cli_exit_codes(tmp_path, capsys):
    # a folder of run folders, as a sweep leaves it: one run that breaks its bound
    thresholds = {"runs": [{"scenario": "1", "controller": "tdc", "cost_J": 1.0, "rms_error_deg": [1, 1, 1]}]}
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(thresholds))
    run = tmp_path / "runs" / "tdc"
    run.mkdir(parents=True)
    summary = {"scenario": "1", "variant": "main", "controller": "tdc", "cost_J": 3.0, "diverged": False,
               "rms_error_deg": [0.1, 0.1, 0.1], "completed": True, "config": {"duration": 30.0}}
    (run / "summary.json").write_text(json.dumps(summary))
    assert regress.main([str(tmp_path / "runs"), "--thresholds", str(tmp_path / "t.yaml")]) == 1
    assert "cost_J" in capsys.readouterr().out
    summary["cost_J"] = 0.5
    (run / "summary.json").write_text(json.dumps(summary))
    assert regress.main([str(tmp_path / "runs"), "--thresholds", str(tmp_path / "t.yaml")]) == 0


def _summary(cost: float, **changes) -> dict:
    summary = {"scenario": "1", "variant": "main", "controller": "tdc", "cost_J": cost, "diverged": False,
               "rms_error_deg": [0.01, 0.01, 0.01], "completed": True, "duration": 30.0, "ts": 0.001,
               **changes}
    return {**summary, "config": {"duration": summary["duration"], **changes.get("config", {})}}  # consistent


def _folder(tmp_path, summaries: dict[str, dict]):
    for name, summary in summaries.items():
        (tmp_path / "runs" / name).mkdir(parents=True)
        (tmp_path / "runs" / name / "summary.json").write_text(json.dumps(summary))
    thresholds = {"runs": [{"scenario": "1", "controller": "tdc", "cost_J": 1.0, "rms_error_deg": [0.069] * 3,
                            "duration": 30.0, "ts": 0.001}]}
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(thresholds))
    return [str(tmp_path / "runs"), "--thresholds", str(tmp_path / "t.yaml")]


def test_a_regressed_seed_among_good_ones_fails(tmp_path, capsys):
    """Every run of an entry is checked, not the first: one regressed seed of four breaks the check."""
    good = {f"seed{i}": _summary(0.5, seed=i) for i in range(3)}
    bad = _summary(0.5, seed=3, rms_error_deg=[0.77, 0.01, 0.01])
    assert regress.main(_folder(tmp_path, {**good, "seed3": bad})) == 1
    out = capsys.readouterr().out
    assert "rms_error_deg joint 1" in out and "seed3" in out and "4 runs checked" in out


@pytest.mark.parametrize("bogus", [{"diverged": "no"}, {"cost_J": "0.5"}, {"rms_error_deg": ["0.01", 0.01, 0.01]},
                                   {"error": "RuntimeError: boom", "diverged": None}, {"error": ""}])
def test_a_bogus_summary_beside_a_good_one_is_refused(tmp_path, capsys, bogus):
    assert regress.main(_folder(tmp_path, {"a_bogus": _summary(0.5, **bogus), "b_good": _summary(0.5)})) == 1
    out = capsys.readouterr().out
    assert ("a valid summary" in out or "the run failed: RuntimeError: boom" in out) and "a_bogus" in out


@pytest.mark.parametrize("changed", [{"rms_error_deg": [5.0, 0.01, 0.01]}, {"completed": False},
                                     {"diverged": True, "diverged_at_s": 0.3}, {"rms_error_deg": [None, 0.01, 0.01]},
                                     {"error": "ZeroDivisionError: late boom"}])
def test_a_copy_of_a_run_that_disagrees_in_any_field_is_checked_not_dropped(tmp_path, capsys, changed):
    """Fifteenth pass: a summary with a run's hash and seed is one run with it only where every recorded field
    agrees (the clocks aside); an edited or regressed copy is checked and breaks the entry."""
    same = {"config_hash": "abc", "seed": 0}
    assert regress.main(_folder(tmp_path, {"tdc": _summary(0.5, **same), "tdc_x": _summary(0.5, **same, **changed)})
                        ) == 1
    assert "tdc_x" in capsys.readouterr().out


def test_an_exact_copy_counts_once_even_with_other_clock_readings(tmp_path, capsys):
    same = {"config_hash": "abc", "seed": 0}
    assert regress.main(_folder(tmp_path, {"tdc": _summary(0.5, **same, wall_time_s=1.0),
                                           "tdc_copy": _summary(0.5, **same, wall_time_s=2.5)})) == 0
    assert "1 run checked" in capsys.readouterr().out


def test_a_failed_run_beside_good_ones_breaks_its_entry_naming_the_failure(tmp_path, capsys):
    failed = {"error": "RuntimeError: boom", "controller": "tdc", "scenario": "1", "variant": "main",
              "completed": False}
    assert regress.main(_folder(tmp_path, {"good": _summary(0.5), "x_failed": failed})) == 1
    assert "the run failed: RuntimeError: boom" in capsys.readouterr().out


def test_a_thresholds_entry_twice_and_a_summary_file_for_a_folder_are_one_line(tmp_path, capsys):
    args = _folder(tmp_path, {"good": _summary(0.5)})
    data = yaml.safe_load((tmp_path / "t.yaml").read_text())
    (tmp_path / "t.yaml").write_text(yaml.safe_dump({"runs": data["runs"] * 2}))
    assert regress.main(args) == 2
    assert "repeats runs[0]" in capsys.readouterr().err
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(data))
    assert regress.main([str(tmp_path / "runs" / "good" / "summary.json"), *args[1:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected a folder of runs or a runs.csv" in err[0]


def test_runs_of_another_duration_are_refused_in_one_line(tmp_path, capsys):
    assert regress.main(_folder(tmp_path, {"short": _summary(0.5, duration=3.0)})) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "duration=3.0 (thresholds: 30.0)" in err[0]


def test_an_interrupted_run_is_no_evidence_and_counts_are_per_entry(tmp_path, capsys):
    """A run stopped early (completed: false) breaks its entry instead of passing it; a runs.csv without a
    pinned column is refused; the per-entry count is the number of runs (relations do not add to it)."""
    assert regress.main(_folder(tmp_path, {"stopped": _summary(0.5, completed=False)})) == 1
    assert "did not complete" in capsys.readouterr().out
    runs = pd.DataFrame([{**_summary(0.5), "rms_error_deg_1": 0.01}]).drop(columns=["duration"])
    with pytest.raises(regress.SettingsMismatch, match="record no duration"):
        regress.check(runs, {"runs": [{"scenario": "1", "controller": "tdc", "duration": 30.0}]})
    counts: dict[str, int] = {}
    two = pd.DataFrame([{**_summary(0.5, seed=i), "rms_error_deg_1": 0.01} for i in range(2)])
    regress.check(two, {"runs": [{"scenario": "1", "controller": "tdc"}],
                        "relations": [{"type": "cost_ratio", "scenario": "1", "better": "tdc", "worse": ["tdc"],
                                       "factor": 2.0}]}, counts=counts)
    assert list(counts.values()) == [2]


def test_a_run_with_other_controller_parameters_is_not_the_paper_preset(tmp_path, capsys):
    """Only the paper preset's parameters meet the thresholds: a run with tdc.kp changed is refused in one
    line naming the parameter, the preset's own section passes; a summary without its config is refused."""
    paper = regress.preset_params("arm3dof", "1", "tdc")
    assert regress.main(_folder(tmp_path / "a", {"good": _summary(0.5, config={"tdc": paper})})) == 0
    changed = {**paper, "kp": 400.0}
    assert regress.main(_folder(tmp_path / "b", {"kp400": _summary(0.5, config={"tdc": changed})})) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kp: 400.0 vs" in err[0]
    assert regress.main(_folder(tmp_path / "c", {"noconfig": {k: v for k, v in _summary(0.5).items()
                                                             if k != "config"}})) == 2


def test_present_only_never_counts_an_entry_without_a_run(tmp_path, capsys):
    args = _folder(tmp_path, {"other": _summary(0.5, controller="impc")})
    assert regress.main([*args, "--present-only"]) == 1  # nothing matched: nothing held
    assert "no run matches" in capsys.readouterr().out
    thresholds = yaml.safe_load((tmp_path / "t.yaml").read_text())
    thresholds["runs"].append({**thresholds["runs"][0], "controller": "impc"})
    thresholds["runs"].append({**thresholds["runs"][0], "controller": "tsmc"})
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(thresholds))
    assert regress.main([*args, "--present-only"]) == 0
    out = capsys.readouterr().out
    assert "1 bounds on 1 runs" in out and "2 bounds skipped: no run" in out


def test_write_thresholds_with_runs_missing_writes_nothing(tmp_path, capsys):
    args = _folder(tmp_path, {"other": _summary(0.5, controller="impc")})
    before = (tmp_path / "t.yaml").read_text()
    assert regress.main([*args, "--write-thresholds"]) == 2
    assert "no runs for 1 entries" in capsys.readouterr().err and (tmp_path / "t.yaml").read_text() == before


def test_write_thresholds_takes_the_worst_seed_and_pins_the_settings(tmp_path):
    args = _folder(tmp_path, {"a": _summary(0.5), "b": _summary(0.8, rms_error_deg=[0.02, 0.01, 0.03])})
    assert regress.main([*args, "--write-thresholds"]) == 0
    (entry,) = yaml.safe_load((tmp_path / "t.yaml").read_text())["runs"]
    assert entry["cost_J"] == pytest.approx(0.96) and entry["rms_error_deg"] == [0.024, 0.012, 0.036]
    assert entry["duration"] == 30.0 and entry["ts"] == 0.001


@pytest.mark.parametrize(("changed", "needle"), [
    ({"preset": "tuned", "config": {"preset": "paper"}}, "contradicts its config.preset"),
    ({"preset": 5}, "preset=5"), ({"preset": "Paper"}, "preset='Paper' is not allowed"),
    ({"config": {"controller": "tsmc"}}, "contradicts its config.controller")])
def test_a_summary_s_label_that_contradicts_its_record_is_refused(tmp_path, capsys, changed, needle):
    """Sixteenth pass: a regressed run relabelled "tuned" (or with a preset that is none) is never dropped as
    another preset's run, nor one whose config names another controller read as this one's."""
    bad = _summary(500.0, **changed)
    assert regress.main(_folder(tmp_path, {"a_bad": bad, "b_good": _summary(0.5)})) == 1
    assert needle in capsys.readouterr().out


def test_a_summary_with_a_key_twice_is_refused(tmp_path, capsys):
    args = _folder(tmp_path, {"b_good": _summary(0.5)})
    (tmp_path / "runs" / "a_twice").mkdir()
    text = json.dumps(_summary(0.5)).replace('"cost_J": 0.5', '"cost_J": 999, "cost_J": 0.5')
    (tmp_path / "runs" / "a_twice" / "summary.json").write_text(text)
    assert regress.main(args) == 1
    assert "'cost_J' is given twice" in capsys.readouterr().out
