"""The Python API for notebooks (issue 18, docs/notebooks.md): driver.run / open_run / Study on
the command line's validation and runs, and examples/drum.ipynb executed with nbclient (a small
cohesive 2D drum, its summary and tables, a Bo sweep of three points, plots)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.whole_machine    # the notebook's kernel runs the drum on 2 ranks (conftest cannot see it)

ROOT = Path(__file__).resolve().parents[1]


def test_bad_input_raises_the_command_lines_message_before_anything_starts(tmp_path, monkeypatch):
    import driver

    monkeypatch.chdir(tmp_path)
    with pytest.raises(driver.DriverError, match=r"^omega_rpm = -3: must be greater than or equal to 0 \[rpm\]$"):
        driver.run("drum", preset="cohesion2d", omega_rpm=-3)
    with pytest.raises(driver.DriverError, match="--preset 'nope': unknown for drum"):
        driver.run("drum", preset="nope")
    with pytest.raises(driver.DriverError, match="scenario = 'mill': unknown"):
        driver.run("mill")
    with pytest.raises(driver.DriverError, match="ranks = 0"):
        driver.run("drum", ranks=0)
    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(driver.DriverError, match="--out"):
        driver.run("drum", out=tmp_path)  # a folder of foreign files is refused, as --out is
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]  # nothing written
    with pytest.raises(driver.DriverError, match="not a run folder"):
        driver.open_run(tmp_path)


def test_the_api_runs_the_command_line(monkeypatch):
    from driver.api import driver_command

    command = driver_command("drum", "cohesion2d", Path("out"), {"bond": 2.0, "fill": None, "movie": True}, 3)
    assert command[1:3] == ["-np", "3"] and command[4:8] == ["-P", "-m", "driver", "drum"]
    assert command[-6:] == ["--set", "bond=2.0", "--set", "fill=null", "--set", "movie=true"]
    from driver import run as api_run
    from driver.run import deck_commands  # the LAMMPS runner module is still importable by name

    assert callable(api_run) and callable(deck_commands)


@pytest.mark.mpi
def test_open_run_gives_summary_params_tables_and_plots(short_tribo_run):
    import driver

    run = driver.open_run(short_tribo_run)
    assert run.complete and run.summary == json.loads((short_tribo_run / "summary.json").read_text())
    assert run.params["scenario"] == "drum" and run.params["tribo"] is True
    tables = run.tables()
    assert {"interface", "velocity_profile", "charge"} <= set(tables)
    charge = tables["charge"]
    assert charge["Q_abs"].iloc[-1] == pytest.approx(run.summary["Q_transferred"])
    assert charge["time"].iloc[-1] == pytest.approx(charge["step"].iloc[-1] * run.params["dt"])
    assert (short_tribo_run / "snapshot.png") in run.plots()


@pytest.mark.mpi
@pytest.mark.slow
def test_the_example_notebook_runs(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    monkeypatch.setenv("TRIBODEM_NOTEBOOK_SIZE", "test")  # the notebook's smaller drum (the kernel inherits it)
    nbclient = pytest.importorskip("nbclient")
    shutil.copy(ROOT / "examples" / "drum.ipynb", tmp_path / "drum.ipynb")
    notebook = nbformat.read(tmp_path / "drum.ipynb", as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = "\n".join(str(out.get("text", "")) + str(out.get("data", {}).get("text/plain", ""))
                        for cell in notebook.cells if cell.cell_type == "code" for out in cell.get("outputs", []))
    assert "'theta'" in outputs and "refused: omega_rpm = -3" in outputs
    images = sum("image/png" in out.get("data", {}) for cell in notebook.cells if cell.cell_type == "code"
                 for out in cell.get("outputs", []))
    assert images >= 3  # two plots of the run, the sweep figure
    cohesive = json.loads((tmp_path / "runs" / "cohesive" / "summary.json").read_text())
    assert cohesive["bond"] == 2.0 and cohesive["n_grains"] == 100
    sweep = [json.loads(p.read_text()) for p in sorted((tmp_path / "runs" / "bo-sweep").glob("*/run/summary.json"))]
    assert sorted(s["bond"] for s in sweep) == [0.0, 1.0, 2.0]
    assert {s["n_grains"] for s in sweep} == {100}  # the sweep's base is the drum above
