"""Movies (issue 18, README.md "Movies"): `python -m driver movie RUN_DIR` on a real short
tribocharged drum run (made with `--set movie=true`, so the run made its movie too), the file
decodes with the dump's frame count and size, a frame equals the snapshot PNG of the same step
(same drawing code), GIF fallback, tube and recoater pictures, bad options."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

imageio = pytest.importorskip("imageio.v2")



@pytest.fixture(scope="module")
def tribo_run(short_tribo_run):
    """conftest.short_tribo_run: a real 0.5 s tribo-mono drum run made with `--set movie=true`."""
    return short_tribo_run


def frames_of(path: Path) -> list[np.ndarray]:
    reader = imageio.get_reader(path)
    try:
        return [np.asarray(frame) for frame in reader]
    finally:
        reader.close()


def dump_steps(run: Path) -> list[int]:
    from analysis.dump import iter_dump_frames

    return [f.step for f in iter_dump_frames(run / "dump.lammpstrj")]


def movie_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-P", "-m", "driver", "movie", *args], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.mpi
def test_movie_true_makes_the_movie_before_the_summary(tribo_run):
    movie = tribo_run / "movie_charge.mp4"
    assert movie.is_file()
    assert movie.stat().st_mtime <= (tribo_run / "summary.json").stat().st_mtime  # summary.json stays last
    frames = frames_of(movie)
    assert len(frames) == len(dump_steps(tribo_run)) == 11
    assert frames[0].shape == (580, 700, 3)  # 7 x 5.8 in at 100 dpi


@pytest.mark.mpi
def test_movie_command_with_patches_speed_fps_and_slice(tribo_run, tmp_path):
    out = tmp_path / "speed.mp4"
    done = movie_cli(str(tribo_run), "--color", "speed", "--fps", "5", "--patches", "--slice", "2", "--dpi", "80",
                     "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"movie: {out}"
    reader = imageio.get_reader(out)
    assert reader.get_meta_data()["fps"] == pytest.approx(5)
    reader.close()
    frames = frames_of(out)
    assert len(frames) == 11 and frames[0].shape == (464, 560, 3)
    # the grains move: the first and the last frame differ
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0


@pytest.mark.mpi
def test_a_movie_frame_is_the_snapshot_png_of_its_step(tribo_run, tmp_path):
    """snapshot.png (the analysis' last frame, speed colours, with the interface fit) against the
    movie frame of the same step drawn at the same size: they differ only by the fit line, its
    legend and the video compression; a frame of another step differs far more."""
    from analysis.movie import MovieOptions, make_movie

    summary = json.loads((tribo_run / "summary.json").read_text())
    last, first = summary["last_step"], dump_steps(tribo_run)[0]
    snapshot = imageio.imread(tribo_run / "snapshot.png")[..., :3].astype(int)
    path = make_movie(tribo_run, tmp_path / "two.mp4", MovieOptions(colour="speed", dpi=150, steps=(first, last)))
    early, same = (f.astype(int) for f in frames_of(path))
    assert same.shape == snapshot.shape == (870, 1050, 3)
    differ_same = (np.abs(same - snapshot).max(axis=2) > 60).mean()
    differ_other = (np.abs(early - snapshot).max(axis=2) > 60).mean()
    assert differ_same < 0.02, differ_same
    assert differ_other > 3 * differ_same, (differ_other, differ_same)


@pytest.mark.mpi
def test_gif_where_no_mp4_is_wanted_and_an_existing_file_is_never_replaced(tribo_run, tmp_path):
    from analysis.movie import MovieOptions, make_movie

    gif = make_movie(tribo_run, tmp_path / "m.gif", MovieOptions(colour="type", dpi=40))
    frames = frames_of(gif)
    assert len(frames) == 11 and frames[0].shape[:2] == (232, 280)
    mine = tmp_path / "mine.mp4"
    mine.write_text("not a movie")
    done = movie_cli(str(tribo_run), "--out", str(mine), "--quiet")
    assert done.returncode == 2 and "exists" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert mine.read_text() == "not a movie"


@pytest.mark.mpi
@pytest.mark.parametrize("args, words", [
    (["--fps", "0"], "--fps 0"),
    (["--fps", "x"], "--fps"),
    (["--color", "layer"], "only for recoater runs"),
    (["--color", "pink"], "invalid choice"),
    (["--slice", "-1"], "--slice -1"),
    (["--out", "/nonexistent/dir/m.mp4"], "does not exist"),
    (["--out", "m.avi"], "must end in .mp4 or .gif"),
])
def test_bad_options_one_line_exit_2(tribo_run, args, words):
    done = movie_cli(str(tribo_run), *args, "--quiet")
    assert done.returncode == 2, done.stderr
    assert words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_a_folder_that_is_not_a_finished_run_is_refused(tmp_path):
    done = movie_cli(str(tmp_path / "nothing"))
    assert done.returncode == 2 and "no such folder" in done.stderr
    (tmp_path / "params.json").write_text(json.dumps({"scenario": "drum"}))
    (tmp_path / "status.json").write_text(json.dumps({"state": "running"}))
    done = movie_cli(str(tmp_path))
    assert done.returncode == 2 and "did not finish" in done.stderr


def _damaged_copy(run: Path, folder: Path, damage) -> Path:
    """A copy of the finished run with its dump, params or deck values changed by damage(copy)."""
    import shutil

    copy = folder / "run"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("movie_*", "*.png"))
    damage(copy)
    return copy


def _cut_dump(copy: Path) -> None:
    text = (copy / "dump.lammpstrj").read_text()
    (copy / "dump.lammpstrj").write_text(text[: int(len(text) * 0.7)])  # the writer killed mid-frame


def _nan_in_dump(copy: Path) -> None:
    lines = (copy / "dump.lammpstrj").read_text().splitlines(keepends=True)
    first_atom = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS")) + 1
    lines[first_atom] = " ".join(["nan" if k == 3 else v for k, v in enumerate(lines[first_atom].split())]) + "\n"
    (copy / "dump.lammpstrj").write_text("".join(lines))


def _bad_params(copy: Path) -> None:
    params = json.loads((copy / "params.json").read_text())
    (copy / "params.json").write_text(json.dumps({**params, "n_grains": "abc"}))


def _bad_deck_values(copy: Path) -> None:
    (copy / "deck_values.json").write_text('{"deck": "in.drum.lmp"\n "dt": 1}')


@pytest.mark.parametrize("damage, words", [(_cut_dump, "truncated"), (_nan_in_dump, "nan in column"),
                                           (_bad_params, "n_grains = 'abc'"), (_bad_deck_values, "not valid JSON")])
def test_a_damaged_run_folder_is_refused_in_one_line(tribo_run, tmp_path, damage, words):
    """What `analyze` refuses (a cut or NaN dump, bad params.json, unreadable deck values), the movie
    refuses too, with one line and exit 2, before drawing anything."""
    copy = _damaged_copy(tribo_run, tmp_path, damage)
    done = movie_cli(str(copy), "--out", str(tmp_path / "m.gif"), "--quiet")
    assert done.returncode == 2, done.stderr
    assert words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "m.gif").exists()


def _rendered(tmp_path: Path, *args: str) -> Path:
    """A real run folder of the driver rendered (params.json of the real scenario) without running."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-P", "-m", "driver", *args, "--render-only", "--out", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return out


def _write_dump(path: Path, frames: list[tuple[int, np.ndarray]]) -> None:
    """A LAMMPS text dump of rows id type radius x y z vx vy vz (any count per frame)."""
    with open(path, "w") as handle:
        for step, rows in frames:
            handle.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\n"
                         "ITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n-1 1\nITEM: ATOMS id type radius x y z vx vy vz\n")
            np.savetxt(handle, rows, fmt="%.9g")


def test_tube_and_recoater_movies_draw_their_machines(tmp_path):
    """The tube (side view, tilted gravity) and the recoater (grains added between frames) with
    synthetic frames in real run folders: the movie has one frame per dump frame, the grains are
    drawn where they are (non-white pixels move with them)."""
    from analysis.movie import MovieOptions, make_movie

    tube = _rendered(tmp_path / "t", "tube", "--preset", "grounded", "--set", "tribo=false")
    params = json.loads((tube / "params.json").read_text())
    length, radius = params["tube_length"], params["radius"]
    rows = lambda x: np.array([[1, 1, radius, x, 0, 0, 0.1, 0, 0]])  # noqa: E731
    _write_dump(tube / "dump.lammpstrj", [(0, rows(0.9 * length)), (100, rows(0.1 * length))])
    frames = frames_of(make_movie(tube, tmp_path / "tube.mp4", MovieOptions(colour="speed", dpi=50)))
    assert len(frames) == 2
    assert frames[0].shape[1] == 500 and frames[0].shape[0] % 2 == 0
    # the grain (yellow: the top of the speed scale) is near the upper end, then near the lower one
    yellow = [(f[..., 0] > 180) & (f[..., 1] > 180) & (f[..., 2] < 120) for f in frames]
    moved = [np.argwhere(a & ~b)[:, 1] for a, b in ((yellow[0], yellow[1]), (yellow[1], yellow[0]))]
    assert moved[0].size and moved[1].size and moved[0].mean() > moved[1].mean() + 100

    rec = _rendered(tmp_path / "r", "recoater", "--preset", "free")
    p = json.loads((rec / "params.json").read_text())
    d = p["diameter"]
    grain = lambda i, x: [i, 1, d / 2, x, d, 0, 0, 0, 0]  # noqa: E731
    _write_dump(rec / "dump.lammpstrj", [(0, np.array([grain(1, d)])),
                                         (50, np.array([grain(1, 0.5 * p["container_length"]), grain(2, d)]))])
    movie = make_movie(rec, tmp_path / "rec.gif", MovieOptions(colour="type", dpi=40))
    first, second = frames_of(movie)
    assert first.shape == second.shape and np.abs(first.astype(int) - second.astype(int)).sum() > 0
