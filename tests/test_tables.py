"""The one naming rule of every table (hexgait.columns, docs/tables.md): what it accepts and
refuses, the resolution numbers are written at, and the writer that refuses a bad column."""

from __future__ import annotations

import pytest

from hexgait.columns import ColumnNameError, cell, check_columns, column_problem, stat_column
from hexgait.study.engine.table import encode_header, encode_rows, write_csv


@pytest.mark.parametrize("name", ["progress_mean_m", "progress_sd_m", "yaw_deg", "t_s",
                                  "clearance_min_m", "mean_speed_ci_low_m_s", "success_rate",
                                  "success_ci_low", "n_episodes", "progress_n", "L1_touch",
                                  "recalls_turn_left", "memory.learning", "grid.seed",
                                  "cost_of_transport_median", "label", "work_j"])
def test_the_rule_accepts_named_units_and_declared_dimensionless_columns(name):
    assert column_problem(name) is None


@pytest.mark.parametrize("name, why", [
    ("progress_m_mean", "the unit goes last: progress_mean_m"),
    ("yaw", "needs its unit last"), ("t", "needs its unit last"),
    ("yaw_rad", "degrees"), ("first_turn_xy", "needs its unit last"),
    ("x", "needs its unit last"), ("progress_m_s_m", "one unit, last")])
def test_the_rule_refuses_a_physical_column_without_its_unit_last(name, why):
    assert why in column_problem(name)


def test_stat_column_puts_the_statistic_before_the_unit():
    assert stat_column("progress_m", "mean") == "progress_mean_m"
    assert stat_column("mean_speed_m_s", "ci_low") == "mean_speed_ci_low_m_s"
    assert stat_column("progress_m", "n") == "progress_n"
    assert stat_column("mean_similarity", "mean") == "mean_similarity_mean"


def test_numbers_are_written_at_their_units_resolution():
    assert cell("t_s", 0.1 + 0.2) == 0.3 and repr(0.1 + 0.2) != "0.3"
    assert cell("x_m", 0.12345678) == 0.123457
    assert cell("yaw_deg", 12.345678) == 12.3457
    assert cell("x_m", -1e-9) == 0.0 and str(cell("x_m", -1e-9)) == "0.0"
    assert cell("similarity", 2 / 3) == 2 / 3  # dimensionless: as its producer rounded it
    assert cell("x_m", float("nan")) != cell("x_m", float("nan"))  # NaN stays NaN
    assert cell("fell", True) is True and cell("step", 7) == 7
    assert encode_rows(["t_s"], [{"t_s": 0.1 + 0.2}]) == "0.3\r\n"


def test_the_table_writer_refuses_a_column_without_a_unit(tmp_path):
    with pytest.raises(ColumnNameError, match=r"x\.csv: column 'yaw' breaks the naming rule"):
        write_csv(tmp_path / "x.csv", ["step", "yaw"], [{"step": 0, "yaw": 0.1}])
    assert not (tmp_path / "x.csv").exists()
    with pytest.raises(ColumnNameError, match="progress_mean_m"):
        encode_header(["progress_m_mean"], "summary.csv")
    check_columns(["run", "20261222T051046Z"], "config_diff.csv", free=["20261222T051046Z"])
    write_csv(tmp_path / "y.csv", ["step", "t_s"], [{"step": 1, "t_s": 0.30000000000000004}])
    assert (tmp_path / "y.csv").read_text() == "step,t_s\n1,0.3\n"
