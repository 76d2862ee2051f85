"""fmpc.experiment.table1 / horizon / reference against `fmpc experiment` (the same rows), with
the GIL released and the C++ threads in use."""

import csv

import pytest

import fmpc
from conftest import count_while, run_cli



def cli_rows(name, tmp_path, *args):
    run_cli("experiment", name, "--out", tmp_path, *args)
    with open(tmp_path / f"{name}.csv", newline="") as f:
        return list(csv.DictReader(f))


def same_rows(py_rows, cli):
    assert len(py_rows) == len(cli)
    for p, c in zip(py_rows, cli):
        assert list(p) == list(c)
        for k, v in c.items():
            if any(t in k for t in ("solve_us", "_us")):
                continue  # timing columns differ from run to run
            expected = None if v == "" else type(p[k])(v) if p[k] is not None else v
            assert p[k] == expected, (k, p[k], v)


def test_table1_equals_fmpc_experiment(tmp_path):
    rows = fmpc.experiment.table1(runs=2, agents=[2, 3], formulation="robust", threads=2)
    assert [(r["agents"], r["formulation"]) for r in rows][:1] == [(2, "robust")]
    assert all(isinstance(r["success_rate"], float) or isinstance(r["success_rate"], int) for r in rows)
    assert {r["architecture"] for r in rows} == {"distributed", "decentralized"}
    same_rows(rows, cli_rows("table1", tmp_path, "--runs", 2, "--agents", "2,3", "--formulation", "robust", "--jobs", 1))
    # threads do not change results; out= keeps the CSV
    one = fmpc.experiment.table1(runs=2, agents=[2, 3], formulation="robust", threads=1, out=tmp_path / "kept")
    same_rows(one, cli_rows("table1", tmp_path / "again", "--runs", 2, "--agents", "2,3", "--formulation", "robust"))
    assert (tmp_path / "kept" / "table1.csv").exists()


def test_horizon_and_reference(tmp_path):
    h = fmpc.experiment.horizon(runs=1, threads=2)
    assert [r["prediction_horizon"] if "prediction_horizon" in r else r.get("hp") for r in h]
    same_rows(h, cli_rows("horizon", tmp_path / "h", "--runs", 1))
    r = fmpc.experiment.reference(runs=1, threads=2)
    same_rows(r, cli_rows("reference", tmp_path / "r", "--runs", 1))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(runs=0), "runs"),
        (dict(runs=1.5), "runs"),
        (dict(agents=[5]), "agents: 5 is not one of"),
        (dict(formulation="fast"), "formulation"),
        (dict(threads=0), "threads"),
    ],
)
def test_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fmpc.experiment.table1(**kwargs)


def test_experiments_release_the_gil():
    assert count_while(lambda: fmpc.experiment.table1(runs=2, agents=[2], formulation="robust")) >= 5
