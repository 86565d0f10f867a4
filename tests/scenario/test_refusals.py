"""What a scenario may not do: name files for Ipopt, take the batch's names, be too large or deep.

Regression tests of issue 18 (a hostile probe of the command line): each failed before the fix.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml
from run_support import course, small, sweep_file, write_yaml

from cartpend_ocp.cli.main import main
from cartpend_ocp.scenario.errors import ScenarioError
from cartpend_ocp.scenario.loading import load_scenario, parse_scenario
from cartpend_ocp.scenario.names import safe_name
from cartpend_ocp.scenario.sweep import collect_runs

CSV_ROWS = "t,x,theta,dx,dtheta,F\n0,-0.2,3.14,0,0,1\n0.5,0,3.14,0,0,1\n1,0.2,3.14,0,0,1\n"


def victim(tmp_path: Path) -> Path:
    path = tmp_path / "victim.txt"
    path.write_text("keep\n")
    return path


# --- 1: no Ipopt option opens or empties a file ---------------------------------------------------
@pytest.mark.parametrize("option", ["output_file", "option_file_name", "hsllib", "pardisolib"])
def test_an_option_naming_a_file_is_refused_and_the_file_never_opened(option, tmp_path, capsys):
    """Even a scenario refused for another reason (a negative mass) must not touch the file."""
    target = victim(tmp_path)
    data = small(solver={"ipopt": {option: str(target)}})
    data["model"]["cart_mass"] = -1.0
    path = write_yaml(tmp_path / "s.yaml", data)
    assert main(["solve", str(path), "--out", str(tmp_path / "runs")]) == 2
    assert target.read_text() == "keep\n"
    err = capsys.readouterr().err
    assert f"solver.ipopt: {option}: " in err and "file" in err.split(f"{option}: ", 1)[1]
    assert len(err.splitlines()) == 2  # the mass and the option, one line each


@pytest.mark.parametrize("command", ["analytic", "portrait"])
def test_analytic_and_portrait_never_open_an_ipopt_output_file(command, tmp_path, capsys):
    target = victim(tmp_path)
    path = write_yaml(tmp_path / "s.yaml", small(solver={"ipopt": {"output_file": str(target)}}))
    assert main([command, str(path)]) == 2
    assert target.read_text() == "keep\n"
    assert "output_file" in capsys.readouterr().err


def test_plot_never_opens_the_output_file_of_a_run_config(tmp_path, capsys):
    from pictures_support import synthetic_run

    target = victim(tmp_path)
    run = synthetic_run(tmp_path / "run")
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["solver"]["ipopt"] = {"output_file": str(target)}
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    assert main(["plot", str(run)]) == 2
    assert target.read_text() == "keep\n"
    (line,) = capsys.readouterr().err.splitlines()
    assert str(run / "config.yaml") in line and "output_file" in line


def test_an_ipopt_options_file_in_the_working_folder_is_never_read(tmp_path, monkeypatch):
    """Ipopt reads ``./ipopt.opt`` by default: neither the option check nor a solve may."""
    target = victim(tmp_path)
    (tmp_path / "ipopt.opt").write_text(f"output_file {target}\nmax_cpu_time 1e-9\n")
    monkeypatch.chdir(tmp_path)
    ocp = {"intervals": 12, "warm_start": "linear"}
    path = write_yaml(tmp_path / "s.yaml", small(ocp=ocp, solver={"ipopt": {"mu_init": 0.1}}))
    assert main(["solve", str(path), "--out", str(tmp_path / "runs"), "--no-plots"]) == 0
    assert target.read_text() == "keep\n"


# --- 5: the batch's own names ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["summary.csv", "Summary.CSV"])
def test_the_batch_summary_table_name_is_reserved(name, tmp_path):
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(small(name=name))
    (line,) = caught.value.problems
    assert line.startswith("name: ") and "summary.csv" in line and "reserved" in line


def test_a_batch_with_a_run_named_summary_csv_is_refused(tmp_path, capsys):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    data = small()
    del data["name"]
    write_yaml(folder / "summary.csv.yaml", data)
    out = tmp_path / "runs"
    assert main(["batch", str(folder), "--out", str(out), "--no-progress"]) == 2
    assert "reserved" in capsys.readouterr().err
    assert not out.exists()


# --- 7: nesting -----------------------------------------------------------------------------------
def test_yaml_nested_thousands_deep_is_bad_input(tmp_path, capsys):
    path = tmp_path / "deep.yaml"
    path.write_text("model: " + "[" * 5000 + "]" * 5000 + "\n")
    assert main(["solve", str(path), "--out", str(tmp_path / "runs")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert str(path) in line and "deep" in line
    assert not (tmp_path / "runs").exists()


# --- 9: relative CSV paths in a sweep -------------------------------------------------------------
def test_swept_warm_start_paths_are_relative_to_the_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "a.csv").write_text(CSV_ROWS)
    (folder / "b.csv").write_text(CSV_ROWS)
    path = sweep_file(folder, "s", {"ocp.warm_start": ["a.csv", "b.csv"]})
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    runs = collect_runs([path])
    starts = [run.scenario.ocp.warm_start for run in runs]
    assert starts == [str((folder / "a.csv").resolve()), str((folder / "b.csv").resolve())]
    stored = yaml.safe_load(runs[0].scenario.to_yaml())["ocp"]["warm_start"]
    assert Path(stored).is_absolute() and Path(stored).is_file()


# --- 11: input size -------------------------------------------------------------------------------
MIB = 1 << 20


def test_an_oversized_scenario_file_is_refused_before_parsing(tmp_path, capsys):
    """A valid scenario padded past the documented 1 MiB with comments."""
    path = write_yaml(tmp_path / "big.yaml", small())
    with path.open("a") as f:
        f.write(("# padding " + "x" * 89 + "\n") * (MIB // 100 + 1))
    assert main(["solve", str(path), "--out", str(tmp_path / "runs")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert str(path) in line and "larger than" in line


def test_an_oversized_warm_start_csv_is_refused_before_parsing(tmp_path):
    """A CSV past the documented 8 MiB."""
    row = "0.1234567890123456,0.1234567890123456,3.14,0,0,1\n"
    with (tmp_path / "big.csv").open("w") as f:
        f.write("t,x,theta,dx,dtheta,F\n")
        f.write(row * (8 * MIB // len(row) + 2))
    path = write_yaml(tmp_path / "s.yaml", small(ocp={"warm_start": "big.csv"}))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (line,) = caught.value.problems
    assert "big.csv" in line and "larger than" in line


def test_the_documented_caps():
    from cartpend_ocp.physics.trajectory import MAX_CSV_BYTES
    from cartpend_ocp.scenario.errors import MAX_SCENARIO_BYTES

    assert (MAX_SCENARIO_BYTES, MAX_CSV_BYTES) == (MIB, 8 * MIB)  # docs/scenario.md


def test_the_size_limit_reads_no_more_than_it_allows(tmp_path):
    """A file that grows as it is read (a pipe, /dev/zero) is cut off at the limit."""
    from cartpend_ocp.physics.files import read_limited

    with pytest.raises(ValueError, match="larger than 1000 bytes"):
        read_limited(Path("/dev/zero"), 1000, "test input")


# --- 13: small things -----------------------------------------------------------------------------
def test_a_number_yaml_reads_as_text_says_how_to_write_it(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small()) + "solver: {tol: 1e-6}\n")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (line,) = caught.value.problems
    assert "solver.tol" in line and "1.0e-6" in line


def test_control_characters_in_names_are_refused(tmp_path, capsys):
    path = write_yaml(tmp_path / "s.yaml", small(name="\x1b[31mred\x1b[0m"))
    assert main(["analytic", str(path)]) == 2
    captured = capsys.readouterr()
    assert "\x1b" not in captured.err + captured.out
    assert "name: " in captured.err


def test_an_unknown_key_with_control_characters_is_shown_escaped(tmp_path, capsys):
    data = small()
    data["model"]["\x1b[2Jevil"] = 1.0
    path = write_yaml(tmp_path / "s.yaml", data)
    assert main(["analytic", str(path)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "unknown key" in err


@pytest.mark.parametrize("intervals", [2, 3])
def test_a_mesh_that_can_never_be_solved_is_refused(intervals):
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(small(ocp={"intervals": intervals}))
    assert caught.value.problems[0].startswith("ocp.intervals: must be >= 4")


def test_distinct_non_ascii_names_stay_distinct(tmp_path):
    assert safe_name("日本") != safe_name("中国")
    folder = tmp_path / "scenarios"
    folder.mkdir()
    for stem in ("日本", "中国"):
        data = small()
        del data["name"]
        write_yaml(folder / f"{stem}.yaml", data)
    names = [run.name for run in collect_runs([folder])]
    assert len(set(names)) == 2
    for name in names:
        assert name == safe_name(name) and len(os.fsencode(name)) <= 255


def test_resolved_config_writes_no_null_keys_that_were_not_given():
    scenario = parse_scenario(course())
    text = scenario.to_yaml()
    items = yaml.safe_load(text)["obstacles"]["items"]
    assert all(None not in item.values() for item in items), items
    assert parse_scenario(yaml.safe_load(text)) == scenario
    unnamed = course()
    del unnamed["obstacles"]["items"][1]["name"]
    item = yaml.safe_load(parse_scenario(unnamed).to_yaml())["obstacles"]["items"][1]
    assert set(item) == {"circle"}
