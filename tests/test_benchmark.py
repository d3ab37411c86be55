"""Trajectory families and the benchmark protocol: a long episode reads one period of a family, a family too
fast for the robot is refused, a protocol file keeps training and test apart, the quick protocol runs end to
end. (The families' formulas, range, speed, rest, period and fit to every robot: tests/test_properties.py.)"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.sim.reference import ReferenceTable, make_reference
from impc_bench.study import protocol as proto
from impc_bench.study.plan import resolve_runs

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ("default", "planar2", "panda7")


def test_a_long_episode_reads_one_period_of_a_family():
    reference = make_reference(make_cfg("reference=multisine", "reference.seed=2").reference)
    ts, steps = 0.001, 40_000
    full = ReferenceTable.build(reference, ts, steps, 16)
    short = ReferenceTable.build(reference, ts, steps, 16, periodic_after=1000)
    assert short.period_steps == 10_000 and len(short.q) < len(full.q) / 3
    for k in (0, 1, 2499, 2500, 12_499, 12_500, 12_501, 39_999):
        for j in (0, 15):  # the controller's lookahead reads rows past the index too
            np.testing.assert_allclose(short.q[short.index(k) + 1 + j], full.q[k + 1 + j], atol=1e-12)


def test_a_family_too_fast_for_the_robot_is_refused():
    with pytest.raises(ConfigError, match="reference=waypoints reference.seed=1 is not allowed"):
        resolve_runs(make_cfg("reference=waypoints", "reference.seed=1", "reference.period=0.5",
                              "reference.waypoints.min_move=0.05"))


def _protocol(tmp_path: Path, **changes) -> Path:
    text = (ROOT / "conf" / "protocol" / "paper_arm.yaml").read_text()
    for old, new in changes.items():
        text = text.replace(old, new)
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


def test_protocol_checks_training_and_test_apart(tmp_path):
    protocol = proto.Protocol.load("default")
    assert {r.label for r in protocol.train}.isdisjoint({r.label for r in protocol.test})
    assert len(protocol.settings().episodes) == len(protocol.train)
    with pytest.raises(ConfigError, match="disjoint"):
        proto.Protocol.load(_protocol(tmp_path, **{"{family: multisine, seed: 11}": "{family: multisine, seed: 1}"}))
    with pytest.raises(ConfigError, match="family the training set does not use"):
        proto.Protocol.load(_protocol(tmp_path, **{"waypoints": "multisine"}))
    with pytest.raises(ConfigError, match="robots"):
        proto.Protocol.load(_protocol(tmp_path, **{"robots: [default]": "robots: [nosuch]"}))


@pytest.mark.parametrize(("change", "needle"), [
    ({"controllers: [impc, tdc, tsmc, ctc]": "controllers: []"}, "controllers=[] is not allowed"),
    ({"robots: [default]": "robots: []"}, "robots=[] is not allowed"),
    ({"objectives: [rms_error_mean_deg, rms_delta_u_mean]": "objectives: [rms_error_mean_deg, rms_error_mean_deg]"},
     "each objective once"),
    ({"references: [{family: cosine}, ": "references: [{family: cosine, seed: 3}, "}, "the cosine has no seed"),
    ({"objectives: [rms_error_mean_deg, rms_delta_u_mean]": "objectives: rms_error_mean_deg"},
     "objectives='rms_error_mean_deg' is not allowed: expected a list"),
    ({"controllers: [impc, tdc, tsmc, ctc]": "controllers: [[tdc]]"}, "not of lists or mappings"),
    ({"robots: [default]": "robots: [{default: 1}]"}, "not of lists or mappings"),
    ({"name: paper_arm": "name: paper_arm\nname: other"}, "the key 'name' is given twice")])
def test_protocol_mistakes_of_the_fifteenth_pass_are_one_line(tmp_path, change, needle):
    with pytest.raises(ConfigError, match=needle.replace("[", "\\[").replace("]", "\\]")) as caught:
        proto.Protocol.load(_protocol(tmp_path, **change))
    assert "\n" not in str(caught.value)


def test_a_protocol_states_its_timing_and_every_episode_runs_with_it(tmp_path):
    """timing: measured in a protocol reaches the trials' and the test episodes' configurations; a timing that
    does not exist is refused in one line; without the key the studies are what they were (ideal, unrecorded)."""
    # (a protocol without the key, scenario1: its studies record no timing, so the earlier ones continue)
    assert proto.Protocol.load("scenario1").settings().recorded().get("timing") is None
    default = proto.Protocol.load("default")  # since issue 28: measured timing, the scenario's limits, Scenarios 1, 3-5
    assert (default.timing, default.limit_rule, default.scenarios) == ("measured", "scenario", ("1", "3", "4", "5"))
    path = _protocol(tmp_path)
    path.write_text(path.read_text() + "\ntiming: measured\n")
    protocol = proto.Protocol.load(path)
    settings = protocol.settings()
    assert settings.timing == "measured" and settings.recorded()["timing"] == "measured"
    from impc_bench.study import tuning

    problem = tuning.Problem.build(tuning.Target("default", "tdc"), settings.replace(duration=0.01))
    assert all(cfg.timing.mode == "measured" for cfg in problem.configs)
    test_cfg = proto.test_config(problem, protocol.test[0], protocol.test_sensing[0], 0.01)
    assert test_cfg.timing.mode == "measured"
    path.write_text(path.read_text().replace("timing: measured", "timing: late"))
    with pytest.raises(ConfigError, match=f"protocol {path.name} timing='late' is not allowed: expected one of "
                                          "ideal, measured, fixed"):
        proto.Protocol.load(path)
    path.write_text(path.read_text().replace("timing: late", "limit_rule: clip"))
    with pytest.raises(ConfigError, match=f"protocol {path.name} limit_rule='clip' is not allowed"):
        proto.Protocol.load(path)


def test_a_protocol_with_constrained_scenarios_runs_every_reference_in_each(tmp_path):
    """scenarios: ['1', '3'] tracks every training and test reference in Scenario 1 and in Scenario 3 (its
    position limit, Table I); the labels keep them apart; the leaderboard gets the excess per limit; an
    unknown scenario or a study scenario is refused in one line."""
    path = _protocol(tmp_path)
    path.write_text(path.read_text() + "\nscenarios: ['1', '3']\n")
    protocol = proto.Protocol.load(path)
    assert len(protocol.train) == 2 * 2 and len(protocol.test) == 2 * 6
    assert {r.scenario for r in protocol.test} == {"1", "3"} and "s3/multisine:11" in {r.label for r in protocol.test}
    from impc_bench.study import tuning

    problem = tuning.Problem.build(tuning.Target("default", "tdc"), protocol.settings().replace(duration=0.01))
    assert [str(c.scenario.name) for c in problem.configs] == ["1", "1", "3", "3"]
    s3 = [r for r in protocol.test if r.scenario == "3"][0]
    cfg = proto.test_config(problem, s3, protocol.test_sensing[0], 0.01)
    assert str(cfg.scenario.name) == "3" and cfg.scenario.limits.position == 1.1  # Table I, Scenario 3
    metrics = proto.test_metrics({"limit_excess_fraction": {"position": 0.25, "velocity": 0.0, "input": 0.1},
                                  "cost_J": 1.0})
    assert metrics["position_excess_fraction"] == 0.25 and metrics["input_excess_fraction"] == 0.1
    for bad in ("['6']", "['1', '1']", "['9']", "[]"):
        path.write_text(path.read_text().replace("scenarios: ['1', '3']", f"scenarios: {bad}"))
        with pytest.raises(ConfigError, match="scenarios="):
            proto.Protocol.load(path)
        path.write_text(path.read_text().replace(f"scenarios: {bad}", "scenarios: ['1', '3']"))


def test_leaderboard_intervals_and_ranks():
    tests = pd.DataFrame([{"robot": "r", "controller": c, "trial": 0, "reference": f"x:{i}", "sensing": "s",
                           "pick": True, "diverged": False, **{m: base + i for m in proto.TEST_METRICS}}
                          for c, base in (("impc", 1.0), ("tdc", 10.0)) for i in range(4)])
    trials = pd.DataFrame([{"robot": "r", "controller": c, "source": "search", "trial": 0, "feasible": True,
                            "pareto": True, "pick": True, **{f"train_{m}": 1.0 for m in proto.TEST_METRICS}}
                           for c in ("impc", "tdc")])
    board = proto.leaderboard(tests, trials).set_index("controller")
    assert board.loc["impc", "cost_J_mean"] == pytest.approx(2.5)
    # a positive quantity: the bootstrap interval of the mean, inside the values' range (never below zero)
    assert 1.0 <= board.loc["impc", "cost_J_lo"] < 2.5 < board.loc["impc", "cost_J_hi"] <= 4.0
    skewed = proto.interval(np.array([0.001, 0.002, 0.001, 0.003, 0.002, 0.5]))  # CTC's J of the issue, in kind
    assert skewed[1] > 0 and skewed[1] < skewed[0] < skewed[2]
    mean, lo, hi = proto.interval(np.array([-1.0, 2.0, 3.0, 4.0]))  # a signed quantity: the t-interval
    half = 3.182446 * np.std([-1, 2, 3, 4], ddof=1) / 2  # t(0.975, 3)
    assert hi - mean == pytest.approx(half, rel=1e-5) and mean - lo == pytest.approx(half, rel=1e-5)
    assert board.loc["impc", "cost_J_rank"] == 1 and board.loc["tdc", "cost_J_rank"] == 2
    assert board.loc["tdc", "cost_J_ratio"] == pytest.approx(11.5)
    assert proto.dominated_share(np.array([[1.0, 1.0]]), np.array([[2.0, 2.0], [0.5, 3.0]])) == (1, 2)




def test_report_labels_protocol_results_of_an_earlier_plant(tmp_path):
    """REPORT never shows the benchmark's ranking as the current plant's when protocol.yaml records another plant
    (or none: results from before it recorded one); results of the current plant carry no such label. A
    controller without a feasible trial is listed as not ranked."""
    import shutil

    import yaml

    from impc_bench.commands.benchmark import plant_record
    from impc_bench.results.report import benchmark_section

    source = Path(__file__).resolve().parents[1] / "results" / "benchmark_scenario1"
    folder = tmp_path / "benchmark"
    shutil.copytree(source, folder)
    meta = yaml.safe_load((folder / "protocol.yaml").read_text())

    def section(plant) -> str:
        (folder / "protocol.yaml").write_text(yaml.safe_dump({**meta, "plant": plant} if plant else
                                                             {k: v for k, v in meta.items() if k != "plant"}))
        lines: list[str] = []
        benchmark_section(lines.append, tmp_path)
        return "\n".join(lines)

    assert "earlier plant" in section(None)
    assert "earlier plant" in section({**plant_record(), "physics_dt": 0.001})
    assert "physics_dt=0.001" in section({**plant_record(), "physics_dt": 0.001})
    assert "earlier plant" not in section(plant_record())
    # made with other settings than the protocol file holds now (default.yaml before issue 28): labelled, with the
    # file that holds them; made with its current settings: no label
    assert "other settings than `conf/protocol/default.yaml` now holds" in section(plant_record())
    assert "they are the settings of `conf/protocol/scenario1.yaml`" in section(plant_record())
    current = {**meta, **proto.recorded_settings(proto.Protocol.load("default")), "plant": plant_record()}
    (folder / "protocol.yaml").write_text(yaml.safe_dump(current))
    lines: list[str] = []
    benchmark_section(lines.append, tmp_path)
    assert "other settings" not in "\n".join(lines)
    # a controller the failure rule left untested (untested.csv) is named below the leaderboard
    assert "Not ranked" not in section(plant_record())
    pd.DataFrame({"line": ["default/tdc: none of its 250 trials is feasible; the closest (trial 7): x"]}).to_csv(
        folder / "untested.csv", index=False)
    assert "Not ranked" in section(plant_record()) and "- default/tdc: none of its 250 trials" in section(
        plant_record())
    assert "no feasible trial)" not in section(plant_record())  # (an untested.csv of before it named them)
    pd.DataFrame({"robot": ["default"], "controller": ["tdc"], "line": ["default/tdc: none of its 250 trials"]}).to_csv(
        folder / "untested.csv", index=False)
    assert "(TDC: no feasible trial)" in section(plant_record())  # the claims cells name it


def test_each_protocol_has_its_own_results_folder_and_the_report_a_subsection_for_each(tmp_path, monkeypatch,
                                                                                        capsys, own_signal_handlers):
    """The default protocol writes results/benchmark/, another results/benchmark_<name>/ (a quick run of scenario1
    never overwrites the default's); REPORT shows every protocol folder under its protocol, says where the default
    protocol has no results yet, and shows results made under another name as the protocol whose settings they
    are."""
    import shutil

    from impc_bench import cli
    from impc_bench.results.report import benchmark_folders, benchmark_section

    assert proto.results_folder("default") == "benchmark" and proto.results_folder("mine") == "benchmark_mine"
    monkeypatch.chdir(tmp_path)
    for name, folder in (("scenario1", "benchmark_scenario1"), ("default", "benchmark")):
        assert cli.main(["benchmark", "--protocol", name, "--claims-only"]) == 2  # nothing recorded there yet
        assert f"--results {tmp_path / 'results' / folder} holds no tests.csv" in capsys.readouterr().err
    committed = Path(__file__).resolve().parents[1] / "results" / "benchmark_scenario1"
    shutil.copytree(committed, tmp_path / "benchmark_scenario1")

    def section() -> str:
        lines: list[str] = []
        benchmark_section(lines.append, tmp_path)
        return "\n".join(lines)

    text = section()
    assert "### Protocol `default` (`results/benchmark/`)" in text and "No results of the current default" in text
    assert "### Protocol `scenario1` (`results/benchmark_scenario1/`)" in text
    assert "Made under the protocol name `default`" in text and "other settings" not in text
    shutil.copytree(committed, tmp_path / "benchmark")  # (scenario1's numbers, as if default's folder held them)
    assert [f.name for f in benchmark_folders(tmp_path)] == ["benchmark", "benchmark_scenario1"]
    text = section()
    assert "No results of the current default" not in text
    assert text.index("(`results/benchmark/`)") < text.index("(`results/benchmark_scenario1/`)")
    assert "other settings than `conf/protocol/default.yaml` now holds" in text  # labelled in default's folder


def test_the_benchmark_re_renders_only_the_report_s_benchmark_section(tmp_path):
    """After a benchmark, REPORT.md's benchmark section is rendered again from results/benchmark/ and says so; the
    sections before and after it stay byte for byte."""
    import shutil

    from impc_bench.results.report import BENCHMARK_HEADING, refresh_benchmark_section

    shutil.copytree(Path(__file__).resolve().parents[1] / "results" / "benchmark_scenario1", tmp_path / "benchmark")
    before, after = "# Report\n\n## Table II\n\nkept 1\n\n", "## Why our numbers differ\n\nkept 2\n"
    (tmp_path / "REPORT.md").write_text(f"{before}{BENCHMARK_HEADING} (`default`)\n\nstale numbers\n\n{after}")
    assert refresh_benchmark_section(tmp_path)
    text = (tmp_path / "REPORT.md").read_text()
    assert text.startswith(before + BENCHMARK_HEADING) and text.endswith(after) and "stale numbers" not in text
    assert "re-rendered by `impc-bench benchmark`" in text and "| robot | sensing | controller |" in text
    (tmp_path / "REPORT.md").write_text(before)  # no benchmark section: nothing to refresh
    assert not refresh_benchmark_section(tmp_path) and (tmp_path / "REPORT.md").read_text() == before


def _tiny_protocol(tmp_path: Path, train: str, test: str) -> list[str]:
    """A protocol of TDC and CTC on the paper's arm, 3 trials of 0.05 s episodes (every trial feasible), and the
    benchmark command that runs it into tmp_path (runs/, r/)."""
    import sys

    (tmp_path / "p.yaml").write_text(
        "name: p\nrobots: [default]\ncontrollers: [tdc, ctc]\nbudget: {trials: 3, startup_trials: 2, seed: 0}\n"
        f"max_saturated_fraction: 1.0\ntrain: {{duration: 0.05, sensing: {{sensor.noise_counts: 0}}, references: "
        f"[{train}]}}\ntest: {{duration: 0.05, sensing: [{{sensor.noise_counts: 0}}], references: [{test}]}}\n")
    return [str(Path(sys.executable).parent / "impc-bench"), "benchmark", "--workers", "1", "--protocol",
            str(tmp_path / "p.yaml"), "--runs-dir", str(tmp_path / "runs"), "--results", str(tmp_path / "r")]


def test_the_width_study_runs_the_picks_on_more_references_and_reports_the_narrowing(tmp_path):
    """benchmark --widths N: refused before the studies are complete; then each pick on the references beyond the
    protocol's (further seeds of its families, disjoint from training), and SUMMARY's width line at up to N."""
    import subprocess

    command = _tiny_protocol(tmp_path, "{family: cosine}, {family: multisine, seed: 12}",
                             "{family: multisine, seed: 11}, {family: waypoints, seed: 21}, "
                             "{family: waypoints, seed: 22}")
    huge = subprocess.run([*command, "--widths", "1000000000"], capture_output=True, text=True, timeout=300)
    assert huge.returncode == 2 and "expected 3 (the protocol's test references) to 96" in huge.stderr, huge.stderr
    early = subprocess.run([*command, "--widths", "6"], capture_output=True, text=True, timeout=300)
    assert early.returncode == 2 and "holds 0 of its 3 trials" in early.stderr, early.stderr
    assert subprocess.run(command, capture_output=True, text=True, timeout=600).returncode == 0
    proc = subprocess.run([*command, "--widths", "6"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    more = pd.read_csv(tmp_path / "r" / "tests_widths.csv")
    # multisine 12 is a training reference: skipped, so multisine 13 is the next
    assert sorted(set(more["reference"])) == ["multisine:13", "multisine:14", "waypoints:23"]
    assert len(more) == 2 * 3 and more["pick"].all()
    widths = pd.read_csv(tmp_path / "r" / "claims_width.csv")
    assert widths["references"].max() == 6
    assert "its picks ran on 6 with benchmark --widths 6" in (tmp_path / "r" / "SUMMARY.md").read_text()


def test_a_stopped_test_phase_resumes_from_its_records_with_the_same_tests_csv(tmp_path):
    """Each finished group of test episodes is recorded (runs-dir/tests.jsonl): a rerun reads the recorded groups
    back instead of running them (a recorded number changed by hand shows up in tests.csv), runs only the rest,
    drops a line a stop cut short, and gives the tests.csv of one uninterrupted run (every number but the step
times, which are measured anew for the groups run again); --fresh anew."""
    import json
    import subprocess

    command = _tiny_protocol(tmp_path, "{family: cosine}",
                             "{family: multisine, seed: 11}, {family: waypoints, seed: 21}")
    first = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    def numbers() -> pd.DataFrame:  # tests.csv but its measured step times
        table = pd.read_csv(tmp_path / "r" / "tests.csv")
        return table[[c for c in table.columns if not c.startswith("step_time")]]

    whole, whole_rows = numbers(), pd.read_csv(tmp_path / "r" / "tests.csv")
    demand = pd.read_csv(tmp_path / "r" / "demand.csv")  # every reference of the protocol, on its robot
    assert list(demand["reference"]) == ["cosine", "multisine:11", "waypoints:21"]
    assert "note:" not in first.stdout  # (limit_rule: hardware)
    records = tmp_path / "runs" / "tests.jsonl"
    lines = records.read_text().splitlines()
    groups = pd.read_csv(tmp_path / "r" / "tests.csv").groupby(["controller", "trial", "reference"]).ngroups
    assert len(lines) == groups >= 4  # (batch 1: a group per front point, reference and sensing level)
    # a stop after two groups, the third cut mid-line
    records.write_text("\n".join(lines[:2]) + "\n" + lines[2][:40])
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"2 of {groups} groups recorded by an earlier run" in again.stdout
    pd.testing.assert_frame_equal(numbers(), whole, check_exact=True)
    recorded = [(row["controller"], row["trial"], row["reference"]) for x in lines[:2] for row in json.loads(x)["rows"]]
    resumed = pd.read_csv(tmp_path / "r" / "tests.csv").set_index(["controller", "trial", "reference"])
    assert resumed.loc[recorded].equals(whole_rows.set_index(["controller", "trial", "reference"]).loc[recorded])
    assert [json.loads(x)["key"] for x in records.read_text().splitlines()] == [json.loads(x)["key"] for x in lines]
    # a recorded group is read, not run again: a number changed in the record is what tests.csv then holds
    edited = json.loads(lines[0])
    edited["rows"][0]["rms_error_mean_deg"] = 123.0
    records.write_text("\n".join([json.dumps(edited), *lines[1:]]) + "\n")
    assert subprocess.run(command, capture_output=True, text=True, timeout=600).returncode == 0
    assert 123.0 in pd.read_csv(tmp_path / "r" / "tests.csv")["rms_error_mean_deg"].to_list()
    from impc_bench.study.test_records import TestRecords  # --fresh: the records start anew

    assert TestRecords(records).rows and not TestRecords(records, fresh=True).rows and not records.exists()


def test_the_reference_demand_counts_the_time_beyond_each_limit_by_inverse_dynamics():
    """demand_beyond: the share of time at which the reference (its |q|, |qdot|, and the torque the nominal arm
    needs by inverse dynamics) is beyond a limit. Limits at the peaks: nothing beyond; a zero torque limit:
    almost all the time (the arm's weight needs a torque wherever it is not hanging); Scenario 5 sets its torque
    limit between the cosine's gravity hold and its peak (Table I), so the cosine is beyond it part of the time,
    and the benchmark's note says that a controller tracking it without enforcing the limit is infeasible."""
    from impc_bench.config import JointLimits
    from impc_bench.sim import scenarios
    from impc_bench.sim.reference import make_reference

    cfg = make_cfg("scenario='5'", "duration=5")
    spec = resolve_runs(cfg)[0]
    reference = make_reference(cfg.reference)
    series = scenarios.reference_series(spec.robot, reference, 5.0)
    peaks = scenarios.reference_extremes(spec.robot, reference, until=5.0)
    for kind in ("position", "velocity", "torque"):
        np.testing.assert_array_equal(series[kind].max(axis=0), peaks[kind])
    at_peaks = JointLimits(*(tuple(peaks[k] * (1 + 1e-9)) for k in ("position", "velocity", "torque")))
    assert set(scenarios.demand_beyond(series, at_peaks).values()) == {0.0}
    zero = JointLimits(at_peaks.position, at_peaks.velocity, (0.0,) * len(at_peaks.torque))
    # (all but the start at rest, where the hanging arm needs no torque)
    assert 0.99 < scenarios.demand_beyond(series, zero)["torque"] < 1.0
    share = scenarios.demand_beyond(series, spec.limits)
    assert 0.05 < share["torque"] < 0.95 and min(spec.limits.torque) < max(peaks["torque"])
    # by hand: the samples whose needed torque exceeds the limit on some joint
    by_hand = (series["torque"] > np.asarray(spec.limits.torque)).any(axis=1).mean()
    assert share["torque"] == by_hand
    by_joint = scenarios.torque_beyond_by_joint(series, spec.limits)  # each joint's own share, none above any's
    np.testing.assert_array_equal(by_joint, (series["torque"] > np.asarray(spec.limits.torque)).mean(axis=0))
    assert by_joint.max() <= share["torque"] <= by_joint.sum()
    demand = pd.DataFrame([{"robot": "default", "set": "train", "scenario": "5", "reference": "s5/cosine",
                            "torque_beyond_fraction": share["torque"], "torque_beyond_joint": 2,
                            "torque_limit_there": 2.0},
                           {"robot": "default", "set": "train", "scenario": "1", "reference": "cosine",
                            "torque_beyond_fraction": 0.0, "torque_beyond_joint": 1, "torque_limit_there": 4.0}])
    (note,) = proto.demand_notes(demand, 0.01)
    assert note.startswith("default, Scenario 5: s5/cosine needs more than the input limit") and "infeasible" in note
    assert proto.demand_notes(demand, 1.0) == []


def test_a_protocol_whose_scenario_5_the_references_exceed_gets_a_note(tmp_path):
    """Scenarios 1 and 5 under limit_rule: scenario: the cosine needs more than Scenario 5's input limit part of
    its time, so reference_demand says so for it (and for no Scenario-1 reference) and demand_notes gives the
    line the benchmark prints and SUMMARY.md holds."""
    path = _protocol(tmp_path)
    path.write_text(path.read_text() + "\nscenarios: ['1', '5']\nlimit_rule: scenario\n")
    protocol = proto.Protocol.load(path)
    demand = proto.reference_demand(protocol)
    assert len(demand) == len(protocol.train) + len(protocol.test)
    s1, s5 = demand[demand["scenario"] == "1"], demand[demand["scenario"] == "5"]
    assert (s1["torque_beyond_fraction"] == 0).all() and (s5["torque_limit_there"] == 2.0).all()  # Table I
    cosine = s5[s5["reference"] == "s5/cosine"].iloc[0]
    assert cosine["torque_beyond_fraction"] > protocol.max_saturated_fraction
    (note,) = proto.demand_notes(demand, protocol.max_saturated_fraction)
    assert note.startswith("default, Scenario 5: s5/cosine needs more than the input limit (joint 2's 2 N m)")


def test_a_controller_without_a_feasible_trial_is_listed_with_its_closest_trial_and_a_lone_one_has_no_claims(
        tmp_path):
    """SUMMARY.md names each controller the failure rule left untested, with the reason of its trial closest to
    the rule (the smallest share at the hardware limit or beyond the input limit); a focus controller with nobody
    beside it gets a sentence, not an empty claims table."""
    from impc_bench.commands import benchmark
    from impc_bench.study import tuning

    reasons = ["torque at the hardware limit on 80.0 % of steps",
               "torque beyond the scenario's input limit on 12.8% of steps", "run error: boom"]
    trials = pd.DataFrame({"trial": [0, 1, 2], "rejected": reasons, "hardware_limit_fraction": [0.8, 0.0, None],
                           "input_excess_fraction": [0.0, 0.128, None]})
    line = benchmark._untested_line(tuning.Target("default", "tdc"), trials)
    assert line == ("default/tdc: none of its 3 trials is feasible; the closest (trial 1): torque beyond the "
                    "scenario's input limit on 12.8% of steps")
    tests = pd.DataFrame([{"robot": "default", "controller": "impc", "trial": 3, "reference": f"multisine:{s}",
                           "family": "multisine", "sensing": "sensor.noise_counts=0", "rms_error_mean_deg": 0.1 * s,
                           "rms_delta_u_mean": 0.2, "cost_J": 0.3 * s, "pick": True} for s in (11, 12, 13)])
    tests.to_csv(tmp_path / "tests.csv", index=False)
    (tmp_path / "SUMMARY.md").write_text("# Benchmark\n")
    assert benchmark.write_claims(tmp_path, None) == 0
    assert "**impc**: no other controller was tested beside it" in (tmp_path / "SUMMARY.md").read_text()


def test_the_claims_name_the_baselines_the_failure_rule_left_untested_and_never_count_them_as_beaten():
    """Where the failure rule left TDC and TSMC without a feasible trial, IMPC's claims cells say it is the only
    feasible one (not 'yes': it wins by feasibility, not by the metric); where one of them is on the board, the
    verdict is against it and the other is named; with nobody compared and nobody infeasible, a dash."""
    from impc_bench.results.benchmark_figures import claims

    board = pd.read_csv(Path(__file__).resolve().parents[1] / "results" / "benchmark_scenario1" / "leaderboard.csv")
    default = board[board["robot"] == "default"]
    alone = claims(default[default["controller"] == "impc"], [("default", "tdc"), ("default", "tsmc"),
                                                             ("planar2", "ctc")])
    row = alone[2].split(" | ")
    assert row[2] == row[3] == "IMPC alone is feasible (TDC, TSMC: no feasible trial)"
    assert row[4] == "IMPC alone is feasible (TDC: no feasible trial)" and row[5] == "– / – |"  # CTC: not untested
    with_tdc = claims(default[default["controller"].isin(["impc", "tdc"])], [("default", "tsmc")])[2].split(" | ")
    plain = claims(default[default["controller"].isin(["impc", "tdc"])])[2].split(" | ")
    assert with_tdc[2] == f"{plain[2]} (TSMC: no feasible trial)" and with_tdc[4] == plain[4]
    assert "yes" in plain[2] or "**no**" in plain[2]


def test_sigterm_in_the_test_phase_stops_it_at_once_and_keeps_the_recorded_groups(tmp_path):
    """SIGTERM to the process group (as Ctrl-C and a scheduler send it) while the test phase runs in two workers
    (the parent alone: tests/test_nothing_lost.py, Launcher.map): the command stops within seconds with 143,
    nothing of it keeps running, and
    tests.jsonl holds only whole groups of whole episodes (a cut-short episode is never recorded as a test
    result). Before, the pool's exit waited for every queued group: the workers ran on for minutes."""
    import json
    import os
    import signal
    import subprocess
    import time

    command = _tiny_protocol(tmp_path, "{family: cosine}", ", ".join(
        f"{{family: multisine, seed: {11 + i}}}" for i in range(8)))
    (tmp_path / "p.yaml").write_text((tmp_path / "p.yaml").read_text().replace(
        "test: {duration: 0.05", "test: {duration: 2.0").replace("[tdc, ctc]", "[tdc]"))
    command[command.index("--workers") + 1] = "2"
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    records = tmp_path / "runs" / "tests.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if records.is_file() and records.read_text().endswith("\n"):
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()[1][-2000:]
    signalled = time.time()
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    took = time.time() - signalled
    assert proc.returncode == 143 and "interrupted (SIGTERM)" in err, err[-2000:]
    # (an episode ends at its next chunk of steps; the 16 groups still queued, ~1 s each, are not run)
    assert took < 8.0, f"{took:.1f} s from SIGTERM to exit"
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # no worker outlived the command
        os.killpg(proc.pid, 0)
    lines = records.read_text().splitlines()
    assert 1 <= len(lines) < 16
    for line in lines:
        for row in json.loads(line)["rows"]:
            assert not row.get("error") and np.isfinite(row["rms_error_mean_deg"]), row


def test_claims_for_a_focus_controller_the_failure_rule_left_untested_are_a_sentence_not_an_error(tmp_path):
    """--focus NAME where NAME had no feasible trial (untested.csv names it, tests.csv has none of it): SUMMARY says
    it was not tested, exit 0; a name that is neither tested nor untested is still refused (exit 2). The committed
    default-protocol results: IMPC alone was tested."""
    import shutil

    from impc_bench.commands.benchmark import write_claims

    committed = Path(__file__).resolve().parent.parent / "results" / "benchmark"
    for name in ("tests.csv", "untested.csv"):
        shutil.copy(committed / name, tmp_path / name)
    assert set(pd.read_csv(tmp_path / "tests.csv")["controller"]) == {"impc"}
    assert write_claims(tmp_path, "tdc,impc") == 0
    summary = (tmp_path / "SUMMARY.md").read_text()
    assert "**tdc**: not tested (no feasible trial under the failure rule" in summary
    assert "**impc**: no other controller was tested beside it" in summary
    claims_csv = pd.read_csv(tmp_path / "claims.csv")  # no claim, but a valid CSV with its columns
    assert claims_csv.empty and {"focus", "against", "ratio_low", "ratio_high", "p_holm", "verdict"} <= set(claims_csv)
    assert write_claims(tmp_path, "nosuch") == 2


def test_the_paper_claims_table_without_impc_is_a_sentence_not_an_empty_table():
    from impc_bench.results.benchmark_figures import claims

    numbers = {f"{m}_{k}": v for m in ("cost_J", "rms_delta_u_mean", "rms_error_mean_deg")
               for k, v in (("mean", 1.0), ("lo", 0.9), ("hi", 1.1))}
    board = pd.DataFrame([{"robot": "default", "sensing": "s0", "controller": "tdc", **numbers}])
    (line,) = claims(board)
    assert line.startswith("IMPC is not on the leaderboard")
    with_impc = pd.concat([board, board.assign(controller="impc")], ignore_index=True)
    assert claims(with_impc, [("default", "tsmc")])[0].startswith("| robot | sensing |")
