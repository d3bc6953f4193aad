"""Generated Slurm / PBS scripts cannot be hijacked by names (issue 13): every value goes through
driver/shell.py (quoted, or refused when it holds a newline). Scripts rendered with hostile study
file names and results folders pass `bash -n`, and running one (with a stand-in mpirun) runs
exactly the driver command, nothing else."""

from __future__ import annotations

import os
import shlex
import stat
import subprocess
from pathlib import Path

import pytest

STUDY = """\
study: tiny
scenario: drum
preset: granular2d
base: {n_grains: 100, drum_radius: 0.02, settle_time: 0.1, run_time: 0.3, transient_time: 0.1}
sweep:
  omega_rpm: [20, 40]
repeats: 1
"""

HOSTILE = ["with space.yaml", "$(touch PWNED_a).yaml", "`touch PWNED_b`.yaml", "a;touch PWNED_c;b.yaml",
           "q'uote\"s & | > <.yaml", "*glob?[x].yaml"]


def cli(capsys, monkeypatch, cwd: Path, *args: str) -> tuple[int, str, str]:
    from driver.cli import main

    monkeypatch.chdir(cwd)
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def pwned(root: Path) -> list[Path]:
    return [p for p in root.rglob("PWNED*")]


@pytest.mark.parametrize("scheduler", ["slurm", "pbs"])
@pytest.mark.parametrize("name", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_names_are_quoted_and_the_scripts_parse(capsys, monkeypatch, tmp_path, scheduler, name):
    study = tmp_path / name
    study.write_text(STUDY)
    results = tmp_path / f"res {name.removesuffix('.yaml')}"
    code, out, err = cli(capsys, monkeypatch, tmp_path, "study", str(study), "submit", "--dry-run",
                         "--scheduler", scheduler, "--results", str(results))
    if '"' in name:  # a double quote cannot go into a #SBATCH / #PBS line: refused, nothing written
        assert code == 2 and "the results folder" in err and "cannot hold" in err and err.count("\n") == 1, err
        assert not results.exists()
        return
    assert code == 0, err
    script = next((results / "batch").glob(f"{scheduler}_*.sh"))
    check = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
    assert check.returncode == 0, check.stderr + script.read_text()
    text = script.read_text()
    directive = "#SBATCH --output=" if scheduler == "slurm" else "#PBS -o "
    log_line = next(line for line in text.splitlines() if line.startswith(directive))
    assert str(results / "batch" / "logs") in log_line
    if " " in str(results):  # a path with spaces is one (double-quoted) directive value
        assert log_line.startswith(directive + '"') and log_line.endswith('"'), log_line
    assert not pwned(tmp_path)


def test_running_a_script_with_hostile_names_runs_only_the_driver_command(capsys, monkeypatch, tmp_path):
    """The rendered Slurm script, run by bash with a stand-in `mpirun` that records its arguments:
    no `$(...)`, backtick or `;` in the names is executed, and the paths arrive intact."""
    venv = tmp_path / "venv $(touch PWNED_venv)"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "activate").write_text(f'export PATH={shlex.quote(str(venv / "bin"))}:"$PATH"\n')
    fake = venv / "bin" / "mpirun"
    fake.write_text('#!/bin/sh\nprintf "%s\\n" "$PWD" "$@" > "$RECORD"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    study = tmp_path / "$(touch PWNED_study);`touch PWNED_tick`.yaml"
    study.write_text(STUDY + f"cluster:\n  venv: {str(venv)!r}\n  setup: ['export TRIBO_SETUP=1']\n")
    results = tmp_path / "res $(touch PWNED_res) ;x"
    code, out, err = cli(capsys, monkeypatch, tmp_path, "study", str(study), "submit", "--dry-run",
                         "--results", str(results))
    assert code == 0, err
    script = results / "batch" / "slurm_0.sh"
    record = tmp_path / "record.txt"
    env = {"PATH": os.environ["PATH"], "SLURM_ARRAY_TASK_ID": "1", "SLURM_ARRAY_JOB_ID": "7", "RECORD": str(record),
           "HOME": str(tmp_path)}
    proc = subprocess.run(["bash", str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert not pwned(tmp_path), pwned(tmp_path)
    cwd, *argv = record.read_text().splitlines()
    run_folder = (tmp_path / "res $(touch PWNED_res) ;x").resolve()
    tasks = (results / "batch" / "tasks_0.txt").read_text().splitlines()
    assert cwd == tasks[1] and cwd.startswith(str(run_folder))
    assert argv == ["-np", "1", "python3", "-P", "-m", "driver", "drum", "--preset", "none", "--config", "request.yaml",
                    "--out", "run", "--quiet"]


@pytest.mark.parametrize("what", ["study file", "results", "setup", "venv"])
def test_a_newline_cannot_inject_a_command_it_is_refused(capsys, monkeypatch, tmp_path, what):
    study = tmp_path / ("evil\ntouch PWNED_nl\n.yaml" if what == "study file" else "s.yaml")
    extra = {"setup": "cluster:\n  setup: [\"echo ok\\ntouch PWNED_setup\"]\n",
             "venv": "cluster:\n  venv: \"/opt/v\\ntouch PWNED_venv\"\n"}.get(what, "")
    study.write_text(STUDY + extra)
    results = tmp_path / ("res\ntouch PWNED_res" if what == "results" else "res")
    code, out, err = cli(capsys, monkeypatch, tmp_path, "study", str(study), "submit", "--dry-run",
                         "--results", str(results))
    assert code == 2, out + err
    assert "newline" in err and err.count("\n") == 1, err
    assert not results.exists() and not pwned(tmp_path)  # refused before anything is written


def test_the_templates_cannot_render_an_unfiltered_value():
    import jinja2

    from driver import shell
    from driver.study import batch_environment

    env = batch_environment()
    with pytest.raises(shell.UnsafeValue, match="without the sh/directive/line/comment filter"):
        env.from_string("run {{ path }}").render(path="/tmp/x; rm -rf ~")
    assert env.from_string("run {{ path | sh }}").render(path="/tmp/x; rm -rf ~") == "run '/tmp/x; rm -rf ~'"
    assert env.from_string("#X {{ v | directive }}").render(v="/a b/c") == '#X "/a b/c"'
    assert env.from_string("#X {{ v | directive }}").render(v="/plain/c_%A.out") == "#X /plain/c_%A.out"
    for bad in ("a\nb", "a\rb", "a\x00b", "a\x1bb"):
        for filt in ("sh", "directive", "line", "comment"):
            with pytest.raises(shell.UnsafeValue):
                env.from_string(f"{{{{ v | {filt} }}}}").render(v=bad)
    with pytest.raises(shell.UnsafeValue, match='cannot hold'):
        env.from_string("{{ v | directive }}").render(v='a"b')
    for name in ("slurm.sh.j2", "pbs.sh.j2"):  # the templates themselves render only filtered values
        source = env.loader.get_source(env, name)[0]
        for expression in jinja2.Environment().parse(source).find_all(jinja2.nodes.Output):
            for node in expression.nodes:
                if not isinstance(node, jinja2.nodes.TemplateData):
                    assert isinstance(node, jinja2.nodes.Filter) and node.name in ("sh", "directive", "line",
                                                                                   "comment"), (name, node)


def test_home_in_cluster_paths_is_expanded_as_in_results(tmp_path):
    """`cluster: venv: ~/venv` was written as `source '~/venv/bin/activate'` (quoted: no shell expands it)
    while `results: ~/x` was expanded."""
    import sys

    home = tmp_path / "home"
    home.mkdir()
    study = tmp_path / "s.yaml"
    study.write_text(STUDY + "results: ~/res\ncluster: {venv: ~/venv, lmp: ~/bin/lmp, plugin_path: ~/plugins}\n")
    for scheduler in ("slurm", "pbs"):
        out = subprocess.run([sys.executable, "-P", "-m", "driver", "study", str(study), "submit", "--dry-run",
                              "--scheduler", scheduler], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                             env={**os.environ, "HOME": str(home)})
        assert out.returncode == 0, out.stderr
        text = next((home / "res" / "batch").glob(f"{scheduler}_*.sh")).read_text()
        assert "~" not in text, text
        for path in ("venv/bin/activate", "bin/lmp", "plugins"):
            assert str(home / path) in text, (path, text)
