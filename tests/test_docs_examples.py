"""Every example of docs/*.md runs, so that the documentation cannot drift from the code.

Convention for the fenced blocks of docs/*.md:

- ```lammps   a complete LAMMPS deck (units, box, grains, the styles, `run N`) that runs in about a
              second. Each one is run as it stands with the wheel's `lmp` (the plugin styles load
              through LAMMPS_PLUGIN_PATH) on 1 and on 2 MPI ranks (`mpirun -np N lmp -in deck`), each
              in a folder of its own; it must end normally ("Total wall time", exit code 0, no ERROR),
              and the thermo output must be the same on 1 and 2 ranks (the styles' results do not
              depend on the domain decomposition) for as long as the run itself is reproducible:
              a granular run amplifies roundoff, so the rows compared are those where a second
              1-rank run with the atoms in another memory order (`atom_modify sort 0 0.0`, which
              changes nothing but the order of sums) still agrees with the first to 1e-8, at
              least the first five rows.
- ```bash     shell commands. A `python -m driver SCENARIO ...` line (with or without `mpirun -np N`)
              is checked through the CLI's own entry point, driver.cli.main, with `--render-only
              --out TMP` added: the command line is accepted as written (scenario, preset, options,
              parameter names and values) and its deck is rendered. Full-size runs take minutes;
              every preset runs for real, shrunk, in tests/test_presets_run.py. A `movie` line
              is parsed by the CLI's parser (its options accepted as written). `--help` and
              `study FILE plan` lines run as written (from the repository root: the paths are
              relative to it); any other line must name an existing script (`sh studies/x.sh`).
- ```          (no language) syntax synopses, file formats, diagrams, sample output: not run.

Any other fence language fails test_every_block_follows_the_convention, and every ```lammps block
is collected (no skip), so a new example is a new test.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tribo_common import thermo_rows

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md"))
MPIRUN = Path(sys.executable).parent / "mpirun"
LMP = Path(sys.executable).parent / "lmp"
FENCE = re.compile(r"^```(\S*)\s*$")
LANGUAGES = {"lammps", "bash", ""}


@dataclass(frozen=True)
class Block:
    page: str
    line: int       # of the opening fence, 1-based
    language: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a markdown page, in order."""
    out, open_at, language, body = [], None, "", []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        match = FENCE.match(line)
        if open_at is None:
            if match:
                open_at, language, body = number, match.group(1), []
        elif line.strip() == "```":
            out.append(Block(path.name, open_at, language, "\n".join(body) + "\n"))
            open_at = None
        else:
            body.append(line)
    assert open_at is None, f"{path.name}:{open_at}: fence not closed"
    return out


ALL = [b for page in DOCS for b in blocks(page)]
LAMMPS = [b for b in ALL if b.language == "lammps"]
BASH = [b for b in ALL if b.language == "bash"]

def test_every_block_follows_the_convention():
    for block in ALL:
        assert block.language in LANGUAGES, f"{block.id}: fence language {block.language!r}: use lammps, bash or none"
    # every page on a style shows a runnable example, and the scenario pages their commands
    pages_with_decks = {b.page for b in LAMMPS}
    assert {"pair_coul_patch.md", "fix_tribo_patch.md", "fix_tribo_wall.md", "pair_cohesion_bond.md"} <= pages_with_decks
    assert {"tube.md", "recoater.md"} <= {b.page for b in BASH}
    for page in DOCS:  # an Examples section holds runnable decks only
        text = page.read_text()
        if "\n## Examples\n" in text:
            section = text.split("\n## Examples\n", 1)[1].split("\n## ", 1)[0]
            fences = [m.group(1) for m in map(FENCE.match, section.splitlines()) if m and m.group(1)]
            assert fences and set(fences) == {"lammps"}, f"{page.name}: Examples must be ```lammps decks"


_RUNS: dict[tuple[str, int, bool], tuple[subprocess.CompletedProcess, Path]] = {}
# the roundoff-only variant of a deck: LAMMPS keeps the atoms in creation order instead of sorting
# them by bin, so every sum over atoms or neighbours runs in another order
UNSORTED = "atom_modify     sort 0 0.0"


def run_deck(block: Block, nprocs: int, tmp_path_factory, unsorted: bool = False):
    """`mpirun -np N lmp -in example.lmp` in a folder of its own (once per block, rank count and
    variant); returns (process, folder)."""
    key = (block.id, nprocs, unsorted)
    if key not in _RUNS:
        name = f"{block.page.removesuffix('.md')}-{block.line}-np{nprocs}{'-unsorted' if unsorted else ''}"
        folder = tmp_path_factory.mktemp(name)
        text = block.text
        if unsorted:
            text, count = re.subn(r"^(atom_style\s.*)$", rf"\1\n{UNSORTED}", text, count=1, flags=re.M)
            assert count == 1, f"{block.id}: no atom_style line"
        (folder / "example.lmp").write_text(text)
        proc = subprocess.run([str(MPIRUN), "-np", str(nprocs), str(LMP), "-in", "example.lmp", "-log", "log.lammps"],
                              cwd=folder, capture_output=True, text=True, timeout=300)
        _RUNS[key] = (proc, folder)
    return _RUNS[key]


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("block", LAMMPS, ids=[b.id for b in LAMMPS])
def test_lammps_example_runs(block, nprocs, tmp_path_factory):
    proc, folder = run_deck(block, nprocs, tmp_path_factory)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "ERROR" not in out, f"{block.id} on {nprocs} rank(s):\n{out[-3000:]}"
    assert "Total wall time" in out
    assert thermo_rows((folder / "log.lammps").read_text()), "no thermo output"


def rows_within(a: np.ndarray, b: np.ndarray, tolerance: float) -> np.ndarray:
    """Per thermo row: whether every value of b is within tolerance x (largest |value| of its column
    in a) of a's."""
    scale = np.maximum(np.abs(a).max(axis=0), 1e-300)
    return np.all(np.abs(a - b) <= tolerance * scale, axis=1)


REPRODUCIBLE, SAME = 1e-8, 1e-6    # the two 1-rank runs' agreement that defines the rows compared; 1 vs 2 ranks
MIN_ROWS = 5    # rows (or all of a shorter output) that every example reproduces


@pytest.mark.parametrize("block", LAMMPS, ids=[b.id for b in LAMMPS])
def test_lammps_example_is_the_same_on_1_and_2_ranks(block, tmp_path_factory):
    runs = [run_deck(block, 1, tmp_path_factory), run_deck(block, 2, tmp_path_factory),
            run_deck(block, 1, tmp_path_factory, unsorted=True)]
    assert all(proc.returncode == 0 for proc, _ in runs)
    one, two, unsorted = (np.array(thermo_rows((folder / "log.lammps").read_text())) for _, folder in runs)
    assert one.shape == two.shape == unsorted.shape
    # the leading rows where the run is still reproducible (roundoff not yet amplified); a style whose
    # results depended on the atoms' order would shorten them, so they must not be too few
    reproducible = rows_within(one, unsorted, REPRODUCIBLE)
    n = len(reproducible) if reproducible.all() else int(np.argmin(reproducible))
    assert n >= min(len(reproducible), MIN_ROWS), f"{block.id}: the 1-rank runs differ from row {n} on"
    same = rows_within(one[:n], two[:n], SAME)
    assert same.all(), f"{block.id}: 1 and 2 ranks differ in row {int(np.argmin(same))} of {n} compared:\n{one[:n] - two[:n]}"


def driver_lines(block: Block) -> list[list[str]]:
    """The command lines of a bash block, comments removed, split as the shell would."""
    return [shlex.split(line, comments=True) for line in block.text.splitlines() if shlex.split(line, comments=True)]


@pytest.mark.parametrize("block", BASH, ids=[b.id for b in BASH])
def test_bash_example_commands_are_accepted(block, tmp_path, monkeypatch, capsys):
    from driver.cli import main
    from driver.scenarios import SCENARIOS

    for k, words in enumerate(driver_lines(block)):
        if words[:1] == ["mpirun"]:
            words = words[3:] if words[1] == "-np" else words[2:]
        if words[:3] != ["python", "-m", "driver"]:
            script = next((w for w in words[1:] if not w.startswith("-")), None)
            assert script and (ROOT / script).is_file(), f"{block.id}: {' '.join(words)}: no such script"
            continue
        argv = words[3:]
        monkeypatch.chdir(ROOT)
        if "--help" in argv or argv[:1] == ["study"]:
            assert argv[:1] != ["study"] or argv[-1] == "plan", f"{block.id}: only `study ... plan` is run"
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse ends --help so
                code = exc.code
            assert code in (0, None), f"{block.id}: {' '.join(words)}: exit {code}\n{capsys.readouterr().err}"
            continue
        if argv[:1] == ["movie"]:  # the options are accepted as written (a movie needs a finished run folder)
            from driver.cli import make_parser

            args = make_parser().parse_args(argv)
            assert args.command == "movie", f"{block.id}: {' '.join(words)}"
            continue
        assert argv[0] in SCENARIOS, f"{block.id}: unknown scenario {argv[0]!r}"
        out = tmp_path / f"cmd{k}"
        if "--out" in argv:  # the example's own folder is replaced by a temporary one (--out is given once)
            at = argv.index("--out")
            argv = argv[:at] + argv[at + 2:]
        code = main([*argv, "--render-only", "--out", str(out)])
        assert code == 0, f"{block.id}: {' '.join(words)}: exit {code}\n{capsys.readouterr().err}"
        assert SCENARIOS[argv[0]].deck_path(out).is_file() and (out / "params.json").is_file()
