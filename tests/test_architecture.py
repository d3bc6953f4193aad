"""Structure of the Python driver (issue 14): the study package imports without the command line
(no cli <-> study cycle), each of its modules imports alone, the old import paths still work, and
the typed scenario interface type-checks (mypy, installed with the test extras)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STUDY_MODULES = ["driver.study", "driver.study.spec", "driver.study.workspace", "driver.study.plan",
                 "driver.study.local", "driver.study.batch", "driver.study.table", "driver.study.command",
                 "driver.study_spec", "driver.scenarios", "driver.console", "driver.cli"]


def _python(code: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=120,
                          **kwargs)


@pytest.mark.parametrize("module", STUDY_MODULES)
def test_each_module_imports_alone_and_the_study_code_never_imports_the_cli(module):
    out = _python(f"import sys, {module}\n"
                  f"assert {module.startswith('driver.cli')!r} or 'driver.cli' not in sys.modules, "
                  f"sorted(m for m in sys.modules if m.startswith('driver'))")
    assert out.returncode == 0, out.stderr


def test_the_old_import_paths_still_give_the_same_objects():
    from driver import study, study_spec
    from driver.cli import fail as cli_fail
    from driver.console import fail
    from driver.study import spec

    assert cli_fail is fail
    for name in ("load_study", "StudyError", "derive_seed", "Run", "Study", "format_wall", "wall_seconds"):
        assert getattr(study_spec, name) is getattr(spec, name)
    for name in ("prepare_run", "run_rate", "run_seconds", "benchmark_rates", "batch_environment",
                 "RUN_OVERHEAD_SECONDS", "add_parser", "main", "load_study"):
        assert hasattr(study, name), name


def test_every_scenario_module_has_the_interface():
    from driver.scenarios import SCENARIOS

    for scenario in SCENARIOS.values():
        for name in ("TEMPLATE", "DECK_NAME", "DUMP_FILE", "derived", "context", "write_initial_grains", "analyze"):
            assert hasattr(scenario.module, name), (scenario.name, name)


TYPED = ["driver/scenarios.py", "driver/cli.py", "driver/console.py", "driver/study/__init__.py",
         "driver/study/command.py", "driver/study/plan.py", "driver/study/workspace.py", "driver/study/local.py",
         "driver/study/batch.py", "driver/study/table.py", "analysis/columns.py"]


def test_the_typed_interfaces_type_check_and_a_mismatched_scenario_is_caught(tmp_path):
    pytest.importorskip("mypy")
    probe = tmp_path / "probe.py"
    probe.write_text(textwrap.dedent("""\
        from driver import drum, recoater
        from driver.config import DrumParameters
        from driver.scenarios import Scenario

        good = Scenario(name="d", summary="", schema=DrumParameters, module=drum)
        params: DrumParameters = good.resolve()
        bad = Scenario(name="d", summary="", schema=DrumParameters, module=recoater)
        """))
    args = [sys.executable, "-m", "mypy", "--ignore-missing-imports", "--follow-imports=silent",
            "--cache-dir", str(tmp_path / "cache"), "--no-error-summary"]
    env = {**os.environ, "MYPYPATH": str(ROOT)}
    clean = subprocess.run([*args, *TYPED], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert clean.returncode == 0, clean.stdout + clean.stderr
    caught = subprocess.run([*args, str(probe)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    errors = [line for line in caught.stdout.splitlines() if ": error:" in line]
    assert len(errors) == 1 and "probe.py:7:" in errors[0], caught.stdout + caught.stderr


def test_the_charge_log_columns_come_from_one_place(tmp_path):
    from analysis import columns, tube, wall
    from analysis.charge import read_charge_log

    (tmp_path / "charge.dat").write_text("# header\n0 1 2 3 4 5 6 7 8\n100 1 2 3 4 5 6 7 8\n")
    log = read_charge_log(tmp_path, {"dt": 0.5})
    assert list(log.columns) == ["step", "Q_abs", "Q_net", "transfers", "contacts", "Q_net_type1", "Q_net_type2",
                                 "Q_abs_type1", "Q_abs_type2", "time"]
    assert log["time"].tolist() == [0.0, 50.0]
    assert tube.WALL_COLUMNS is columns.WALL_COLUMNS and len(columns.WALL_COLUMNS) == 1 + 11
    assert wall.WALL_FINAL_KEYS is columns.WALL_FINAL_KEYS
