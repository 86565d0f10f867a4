"""Reading and checking rig logs: every refusal names the line."""

from __future__ import annotations

import numpy as np
import pytest

from cartpend_ocp.identify.log import LogError, check_log, minimum_samples, parse_log, read_log

GOOD = "t,x,theta,F\n0,0,3.14,0\n0.005,0.001,3.141,1.5\n0.01,0.002,3.142,-2\n"


def _refusal(text: str) -> list[str]:
    with pytest.raises(LogError) as info:
        parse_log(text, source="run.csv")
    return info.value.problems


def test_a_good_log_is_read():
    log = parse_log(GOOD, source="run.csv")
    assert log.samples == 3
    np.testing.assert_allclose(log.force, [0, 1.5, -2])
    assert log.where(1) == "run.csv: line 3"


def test_columns_may_come_in_any_order_with_extras():
    log = parse_log("F,theta,t,x,dx\n1,3,0,0.1,9\n2,3.1,0.1,0.2,9\n")
    np.testing.assert_allclose(log.t, [0, 0.1])
    np.testing.assert_allclose(log.x, [0.1, 0.2])
    np.testing.assert_allclose(log.force, [1, 2])


def test_a_missing_column_is_refused_on_line_1():
    (line,) = _refusal("t,x,F\n0,0,0\n")
    assert line.startswith("run.csv: line 1:") and "'theta'" in line


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("0.01,abc,3.1,0", "'x' is not a number"),
        ("0.01,0,nan,0", "'theta' is nan"),
        ("0.01,0,3.1,inf", "'F' is inf"),
        ("0.01,0,3.1", "expected 4 fields, got 3"),
    ],
)
def test_a_bad_number_is_refused_with_its_line(row, needle):
    problems = _refusal(GOOD + row + "\n")
    assert problems == [f"run.csv: line 5: {needle}" + problems[0].split(needle, 1)[1]]


def test_times_must_increase():
    (line,) = _refusal("t,x,theta,F\n0,0,3,0\n0.01,0,3,0\n0.01,0,3,0\n")
    assert line.startswith("run.csv: line 4: t = 0.01 s does not increase")


def test_every_bad_line_is_listed():
    problems = _refusal("t,x,theta,F\n0,a,3,0\n0.01,0,b,0\n")
    assert [p.split(":")[1].strip() for p in problems] == ["line 2", "line 3"]


def test_a_header_without_samples_is_refused():
    assert "no samples" in _refusal("t,x,theta,F\n")[0]


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "none.csv")


def test_the_csv_round_trip(tmp_path):
    t = np.arange(50) * 0.005
    log = parse_log(
        "t,x,theta,F\n" + "".join(f"{a},{0.1 * a},{np.pi + a},{np.sin(a)}\n" for a in t)
    )
    path = tmp_path / "run.csv"
    path.write_text(log.to_csv())
    again = read_log(path)
    np.testing.assert_allclose(again.theta, log.theta, rtol=1e-9)
    assert again.first_line == 2


def _log(samples: int, x=None, theta=None):
    t = np.arange(samples) * 0.005
    x = np.zeros(samples) if x is None else x
    theta = np.full(samples, np.pi) if theta is None else theta
    body = "".join(f"{a},{b},{c},0\n" for a, b, c in zip(t, x, theta, strict=True))
    return parse_log("t,x,theta,F\n" + body, source="run.csv")


def test_too_few_samples_for_the_parameters():
    needed = minimum_samples(5)
    check_log(_log(needed), n_estimated=5)
    with pytest.raises(LogError, match=f"too few for 5 parameters .*at least {needed}"):
        check_log(_log(needed - 1), n_estimated=5)


def test_the_fitted_share_counts():
    with pytest.raises(LogError, match="too few"):
        check_log(_log(minimum_samples(5)), n_estimated=5, fit_fraction=0.75)


def test_a_wrapped_angle_is_refused():
    theta = np.full(200, np.pi)
    theta[120:] -= 2 * np.pi
    with pytest.raises(LogError, match="line 122: theta jumps by -6.28 rad"):
        check_log(_log(200, theta=theta), n_estimated=1)


def test_a_cart_off_the_rail_is_reported_not_fitted():
    x = np.linspace(0.0, 0.6, 200)
    with pytest.raises(LogError) as info:
        check_log(_log(200, x=x), n_estimated=1, rail=(-0.5, 0.5))
    (line,) = info.value.problems
    first_off = int(np.argmax(x > 0.5))
    assert line.startswith(f"run.csv: line {first_off + 2}: x = ")
    assert "off the rail [-0.5, 0.5]" in line and "up to 100.0 mm" in line
    check_log(_log(200, x=x), n_estimated=1, rail=(-0.5, 0.5), allow_off_rail=True)


def test_a_file_above_the_size_limit_is_refused_before_parsing(tmp_path):
    path = tmp_path / "big.csv"
    path.write_text(GOOD)
    with pytest.raises(LogError, match=r"big.csv: larger than .*, the most a rig log may be"):
        read_log(path, max_bytes=len(GOOD) - 1)
    assert read_log(path, max_bytes=len(GOOD)).samples == 3


def test_a_folder_and_a_binary_file_are_refused(tmp_path):
    with pytest.raises(LogError, match="is a folder, not a log file"):
        read_log(tmp_path)
    (tmp_path / "bin.csv").write_bytes(b"t,x,theta,F\n\xff\xfe\n")
    with pytest.raises(LogError, match="not a UTF-8 text file"):
        read_log(tmp_path / "bin.csv")


def test_a_byte_order_mark_before_the_header_is_skipped():
    assert parse_log("\ufeff" + GOOD).samples == 3
