"""``cartpend-ocp identify`` and ``excite`` as a user runs them: directories, exit codes,
one line per bad input with the log's line number, nothing written for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from identification_support import synthetic_run
from run_support import small, write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.identify import log as log_module
from cartpend_ocp.identify.api import IdentifySettings, identify
from cartpend_ocp.identify.log import RigLog
from cartpend_ocp.runs import identification as runs_identification
from cartpend_ocp.scenario.loading import load_scenario
from cartpend_ocp.solve.api import solve_scenario

PLOTS = ["correlation.png", "fit.png", "residuals.png"]


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory) -> Path:
    return write_yaml(tmp_path_factory.mktemp("scenario") / "small.yaml", small())


@pytest.fixture(scope="module")
def run(scenario_file):
    """A 4 s log of the near-sign rig with quantised encoders."""
    return synthetic_run(load_scenario(scenario_file).model.to_model(), 4.0, seed=7)


@pytest.fixture(scope="module")
def rig_log(run, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("log") / "rig.csv"
    path.write_text(run.log.to_csv())
    return path


def identify_cli(log: Path, scenario: Path, out: Path, *extra: str) -> int:
    return main(["identify", str(log), "--scenario", str(scenario), "--out", str(out), *extra])


def test_identify_writes_its_directory_and_the_estimates_plan(
    rig_log, scenario_file, tmp_path, capsys
):
    assert identify_cli(rig_log, scenario_file, tmp_path, "--json") == 0
    printed = json.loads(capsys.readouterr().out)
    folder = tmp_path / "rig"
    assert printed.pop("identification_dir") == str(folder.resolve())
    assert sorted(p.name for p in folder.iterdir()) == [
        "identification.json",
        "identified.yaml",
        "plots",
    ]
    assert sorted(p.name for p in (folder / "plots").iterdir()) == PLOTS
    body = json.loads((folder / "identification.json").read_text())
    assert body == printed
    assert body["status"] == "identified" and body["samples"] == 801 and body["seconds"] > 0
    assert set(body["residual_rms"]) == {"x", "theta"}
    for entry in body["estimates"].values():
        assert entry["ci95"][0] < entry["value"] < entry["ci95"][1]
        assert entry["ci95_total"][0] <= entry["ci95"][0] and entry["std"] > 0
    identified = load_scenario(folder / "identified.yaml")
    assert identified.model.cart_mass == pytest.approx(body["estimates"]["cart_mass"]["value"])
    solution = solve_scenario(identified)
    assert solution.status == "solved", solution.message


def test_an_existing_directory_is_refused_unless_overwritten(
    rig_log, scenario_file, tmp_path, capsys
):
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots") == 0
    (tmp_path / "rig" / "identification.json").write_text("{}")
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots") == 2
    assert "exists already" in capsys.readouterr().err
    assert (tmp_path / "rig" / "identification.json").read_text() == "{}"
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots", "--overwrite") == 0
    assert sorted(p.name for p in (tmp_path / "rig").iterdir()) == [
        "identification.json",
        "identified.yaml",
    ]


def test_a_folder_it_did_not_write_is_never_replaced(rig_log, scenario_file, tmp_path, capsys):
    (tmp_path / "rig").mkdir()
    (tmp_path / "rig" / "mine.txt").write_text("keep")
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots", "--overwrite") == 2
    assert "is not a directory this command wrote" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "rig").iterdir()] == ["mine.txt"]


def _bad(text: str, folder: Path) -> Path:
    path = folder / "bad.csv"
    path.write_text(text)
    return path


GOOD = "t,x,theta,F\n" + "".join(f"{0.005 * k:g},0,3.1416,0\n" for k in range(3))
BAD_LOGS = {
    "missing column": ("t,x,F\n0,0,0\n", "line 1: missing column 'theta'"),
    "text in a number": (GOOD + "0.015,abc,3.1416,0\n", "line 5: 'x' is not a number: 'abc'"),
    "NaN in a number": (GOOD + "0.015,0,nan,0\n", "line 5: 'theta' is nan"),
    "non-increasing t": (GOOD + "0.01,0,3.1416,0\n", "line 5: t = 0.01 s does not increase"),
    "too few samples": (GOOD, "3 samples to fit, too few for 5 parameters"),
}


@pytest.mark.parametrize("case", sorted(BAD_LOGS))
def test_a_bad_log_is_refused_with_its_line_and_nothing_is_written(
    case, scenario_file, tmp_path, capsys
):
    text, expected = BAD_LOGS[case]
    path = _bad(text, tmp_path)
    out = tmp_path / "out"
    assert identify_cli(path, scenario_file, out, "--validate-fraction", "0") == 2
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert line.startswith(f"cartpend-ocp: error: {path}: {expected}"), line
    assert captured.out == "" and not out.exists()


def test_a_log_above_the_size_limit_is_refused_before_parsing(
    rig_log, scenario_file, tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr(log_module, "MAX_LOG_BYTES", 1000)
    monkeypatch.setattr(log_module, "parse_log", pytest.fail)
    assert identify_cli(rig_log, scenario_file, tmp_path / "out") == 2
    assert "larger than" in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        (["--estimate", "cart_mas"], "--estimate: unknown parameter 'cart_mas'"),
        (["--validate-fraction", "1"], "--validate-fraction: must lie in [0, 1)"),
    ],
)
def test_bad_options_name_the_option(option, expected, rig_log, scenario_file, tmp_path, capsys):
    assert identify_cli(rig_log, scenario_file, tmp_path / "out", *option) == 2
    assert capsys.readouterr().err.startswith(f"cartpend-ocp: error: {expected}")


def test_a_cart_off_the_rail_is_reported_not_fitted(run, scenario_file, tmp_path, capsys):
    log = run.log
    shifted = RigLog(log.t, log.x + 0.45, log.theta, log.force)
    path = tmp_path / "off.csv"
    path.write_text(shifted.to_csv())
    first = int(np.argmax(shifted.x > 0.5))
    assert identify_cli(path, scenario_file, tmp_path / "out", "--no-plots") == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"cartpend-ocp: error: {path}: line {first + 2}: x = ")
    assert "off the rail [-0.5, 0.5]" in line and not (tmp_path / "out").exists()
    code = identify_cli(path, scenario_file, tmp_path / "out", "--no-plots", "--allow-off-rail")
    body = json.loads((tmp_path / "out" / "off" / "identification.json").read_text())
    assert code == 0 and any("off the rail" in w for w in body["warnings"])


def test_a_fit_that_fails_exits_1_and_says_why(
    rig_log, scenario_file, tmp_path, capsys, monkeypatch
):
    def one_iteration(log, scenario, settings):
        settings = IdentifySettings(max_iter=1, hessian="gauss-newton", smoothing_check=False)
        return identify(log, scenario, settings)

    monkeypatch.setattr(runs_identification, "identify", one_iteration)
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots") == 1
    folder = tmp_path / "rig"
    body = json.loads((folder / "identification.json").read_text())
    assert body["status"] == "failed" and "did not converge" in body["message"]
    assert not (folder / "identified.yaml").exists()
    assert "rig.csv: failed" in capsys.readouterr().out


def test_an_identification_that_raises_is_recorded(
    rig_log, scenario_file, tmp_path, capsys, monkeypatch
):
    def raising(log, scenario, settings):
        raise RuntimeError("injected")

    monkeypatch.setattr(runs_identification, "identify", raising)
    assert identify_cli(rig_log, scenario_file, tmp_path, "--no-plots") == 1
    body = json.loads((tmp_path / "rig" / "identification.json").read_text())
    assert body["status"] == "failed" and "RuntimeError: injected" in body["message"]
    assert "injected" in (tmp_path / "rig" / "identify.log").read_text()


def test_excite_writes_the_profile_and_its_predictions(scenario_file, tmp_path, capsys):
    command = ["excite", str(scenario_file), "--duration", "2", "--max-iter", "3"]
    assert main([*command, "--out", str(tmp_path), "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    folder = tmp_path / "small-excitation"
    assert body.pop("excitation_dir") == str(folder.resolve())
    assert sorted(p.name for p in folder.iterdir()) == [
        "excitation.csv",
        "excitation.json",
        "multisine.csv",
        "plots",
    ]
    profile = (folder / "excitation.csv").read_text().splitlines()
    assert profile[0] == "t,F" and len(profile) == 1 + 401
    force = np.loadtxt(folder / "excitation.csv", delimiter=",", skiprows=1)[:, 1]
    assert np.max(np.abs(force)) <= 0.5 * 20.0 + 1e-9  # half the scenario's force limit
    assert body["status"] == "designed" and set(body["std_ratio"]) == set(body["predicted_std"])
    assert min(body["rail_margins"]) >= 0.05
    assert (folder / "plots" / "excitation.png").is_file()


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        (["--duration", "-1"], "--duration: must be > 0, got -1"),
        (["--hold", "0.03"], "--hold: must be a multiple of 0.02 s"),
    ],
)
def test_excite_refuses_bad_options(option, expected, scenario_file, tmp_path, capsys):
    assert main(["excite", str(scenario_file), "--out", str(tmp_path / "o"), *option]) == 2
    assert capsys.readouterr().err.startswith(f"cartpend-ocp: error: {expected}")
    assert not (tmp_path / "o").exists()
