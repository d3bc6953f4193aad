"""Parameter validation: clear one-line errors naming the parameter, exit code 2, nothing written."""

from __future__ import annotations

import math
import re

import pytest

from driver.config import ConfigError, DrumParameters, build, parse_assignments
from driver.contact import ContactModel
from driver.scenarios import SCENARIOS


@pytest.mark.parametrize(
    "assignment, names",
    [
        ("radius=-0.001", ["radius", "greater than or equal to 0.000001"]),  # GRAIN_RADIUS_MIN
        ("omega_rpm=-1", ["omega_rpm", "greater than or equal to 0"]),
        ("bond=-0.5", ["bond", "greater than or equal to 0"]),
        ("polydispersity=0.7", ["polydispersity", "less than 0.5"]),
        ("dimension=4", ["dimension", "2 or 3"]),
        ("ends=open", ["ends", "'periodic', 'frictional' or 'frictionless'"]),
        ("colour=red", ["unknown parameter 'colour'", "omega_rpm"]),
        ("n_grains=abc", ["n_grains", "integer"]),
    ],
)
def test_bad_values_are_named_with_the_allowed_range(assignment, names):
    with pytest.raises(ConfigError) as err:
        build(DrumParameters, SCENARIOS["drum"].preset("cohesion2d"), parse_assignments([assignment])).resolved()
    message = str(err.value)
    assert "\n" not in message
    for name in names:
        assert name in message


def test_fill_must_be_below_one():
    with pytest.raises(ConfigError, match=r"fill = 1.2: must be less than 1"):
        build(DrumParameters, {"fill": 1.2, "n_grains": None})


def test_a_fill_that_cannot_fit_is_rejected_with_the_largest_that_fits():
    with pytest.raises(ConfigError, match=r"at most \d+ grains of this size fit \(fill <= 0\.\d+\)"):
        build(DrumParameters, {"fill": 0.95, "n_grains": None}).resolved()
    with pytest.raises(ConfigError, match=r"n_grains = 5000 .* must be < 1"):
        build(DrumParameters, {"n_grains": 5000}).resolved()


def test_two_of_count_radius_fill_determine_the_third():
    by_count = build(DrumParameters, {"n_grains": 1000, "radius": None, "fill": 0.5}).resolved()
    by_radius = build(DrumParameters, {"n_grains": None, "radius": by_count.radius, "fill": 0.5}).resolved()
    assert by_radius.n_grains == 1000
    by_both = build(DrumParameters, {"n_grains": 1000, "radius": by_count.radius, "fill": None}).resolved()
    assert by_both.fill == pytest.approx(0.5)
    with pytest.raises(ConfigError, match="exactly two"):
        build(DrumParameters, {"n_grains": 1000, "radius": 0.001, "fill": 0.5})


def test_cohesion2d_preset_is_the_specified_drum():
    p = build(DrumParameters, SCENARIOS["drum"].preset("cohesion2d")).resolved()
    assert (p.dimension, p.n_grains, p.omega_rpm, p.mu, p.bond) == (2, 1000, 30.0, 0.6, 2.0)
    assert p.drum_radius / p.radius == pytest.approx(50)
    assert 0.45 < p.fill < 0.55  # half-filled


def test_time_step_resolves_a_contact_in_twenty_steps():
    """dt = t_c/20 with t_c of a damped linear spring (docs/model.md, "Time step")."""
    model = ContactModel(k_n=200, restitution=0.7, kt_ratio=2 / 7, mu=0.6, mu_roll=0.005, mu_spin=0.005, density=2500)
    m = model.mass(0.001)
    m_eff = m / 2
    eta = model.damping(m_eff)
    # the damped spring's amplitude decays by e over one half period: exp(-eta t_c / (2 m*)) = e
    assert math.exp(-eta * model.contact_time(m_eff) / (2 * m_eff)) == pytest.approx(0.7, rel=1e-12)
    assert model.time_step(0.001, 20) == pytest.approx(model.contact_time(m_eff) / 20)


def test_cli_error_exits_2_and_writes_nothing(driver_cli, rejected, tmp_path):
    out = driver_cli("drum", "--set", "omega_rpm=-3", "--out", "run")
    rejected(out, "omega_rpm", tmp_path / "run")
    assert out.stderr.strip() == "error: omega_rpm = -3: must be greater than or equal to 0 [rpm]"
    assert not (tmp_path / "runs").exists()


def test_cli_error_under_mpi_is_printed_once(driver_cli):
    out = driver_cli("drum", "--set", "fill=2", nprocs=2)
    assert out.returncode == 2
    assert out.stderr.count("error: ") == 1 and "fill" in out.stderr


def test_unknown_preset_and_bad_config_file(driver_cli, tmp_path):
    out = driver_cli("drum", "--preset", "nope")
    assert out.returncode == 2 and "allowed: cohesion2d" in out.stderr
    (tmp_path / "p.yaml").write_text("omega_rpm: 20\nfriction: 0.3\n")
    out = driver_cli("drum", "--config", "p.yaml")
    assert out.returncode == 2 and "unknown parameter 'friction'" in out.stderr


def test_a_config_value_that_is_a_list_or_table_is_named(driver_cli, tmp_path):
    (tmp_path / "c.yaml").write_text("omega_rpm: 20\nn_grains: [1, 2]\nbase: {bond: 1}\n")
    out = driver_cli("drum", "--config", "c.yaml", "--render-only")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "n_grains, base" in lines[0] and "omega_rpm" not in lines[0], out.stderr
    assert not (tmp_path / "runs").exists()


def test_config_file_yaml_and_toml_and_precedence(tmp_path):
    from driver.cli import make_parser, resolve_parameters

    (tmp_path / "a.toml").write_text("omega_rpm = 12.5\nbond = 1.0\n")
    args = make_parser().parse_args(["drum", "--config", str(tmp_path / "a.toml"), "--set", "bond=3"])
    params, preset, given = resolve_parameters(SCENARIOS["drum"], args)
    assert (params.omega_rpm, params.bond, preset) == (12.5, 3.0, SCENARIOS["drum"].default_preset)
    assert given == {"omega_rpm", "bond"}  # the file's and --set's names, not the preset's


@pytest.mark.parametrize("args, warned", [
    (["drum", "--preset", "cohesion2d", "--set", "size_ratio=3", "--set", "width=0.02"],
     "size_ratio (needs bidisperse = true), width (needs dimension = 3)"),
    (["drum", "--preset", "granular3d", "--set", "p=0.3"], "p (needs tribo = true)"),
    (["drum", "--preset", "tribo-mono", "--set", "debye_length=2"], "debye_length (needs screening = screened)"),
    (["drum", "--preset", "tribo-mono", "--set", "coulomb=false", "--set", "coulomb_every=10"],
     "coulomb_every (needs coulomb = true)"),
    (["drum", "--preset", "trapped-bi", "--set", "n_patches=4", "--set", "z0=1e-6"],
     "n_patches (needs charging = patch), z0 (needs charging = condenser)"),
    (["tube", "--set", "wall=grounded", "--set", "rho_H=5"], "rho_H (needs charging = trapped)"),
    (["drum", "--preset", "tribo-bi", "--set", "size_ratio=1.5"], None),  # all in effect: no warning
    (["drum", "--preset", "cohesion2d"], None),  # the preset's own inert values are not the user's
    (["drum", "--preset", "cohesion2d", "--set", "size_ratio=2.0"], None),  # its default: nothing changed
    (["drum", "--preset", "trapped-bi"], None),  # the preset's p = 0.3 has no effect, but the user did not set it
    (["drum", "--preset", "trapped-bi", "--set", "p=0.2"], "p (needs charging = patch)"),
    (["drum", "--preset", "granular3d", "--set", "work_function_2=4"], "work_function_2 (needs tribo = true)"),
    (["drum", "--preset", "condenser-wall", "--set", "p_D=0.3"],
     "p_D (needs a patch wall (tribo = true, charging = patch, wall = insulating or grounded))"),
    (["recoater", "--set", "heap_grains=500", "--set", "heap_factor=2"], "heap_factor (needs heap_grains = null)"),
])
def test_a_setting_without_effect_is_named_in_one_warning(capsys, monkeypatch, tmp_path, args, warned):
    """Only what the user set: --set, or a --config of some parameters (not the preset's values)."""
    from driver.cli import main

    monkeypatch.chdir(tmp_path)
    assert main([*args, "--render-only", "--out", "deck"]) == 0
    err = capsys.readouterr().err
    if warned is None:
        assert "without effect" not in err, err
    else:
        line = next(line for line in err.splitlines() if "without effect" in line)
        assert line == f"warning: set, but without effect in this run: {warned}", err


def test_help_lists_scenarios_presets_and_parameters_with_units(driver_cli):
    top = driver_cli("--help")
    assert top.returncode == 0 and "drum" in top.stdout and "cohesion2d" in top.stdout
    sub = driver_cli("drum", "--help")
    for text in ("omega_rpm", "[rpm]", "drum_radius", "[m]", "granular3d", "bond"):
        assert text in sub.stdout


@pytest.mark.parametrize("scenario, name", [("drum", "settle_time"), ("drum", "transient_time"),
                                            ("tube", "rest_window"), ("recoater", "rest_time")])
def test_a_duration_below_one_time_step_is_refused_with_a_bound_that_holds(scenario, name):
    with pytest.raises(ConfigError) as info:
        SCENARIOS[scenario].resolve({name: 1e-9})
    bound = float(re.search(r"must be (?:0 or )?>= ([0-9.e+-]+) s \(dt = ", str(info.value)).group(1))
    SCENARIOS[scenario].resolve({name: bound})  # the bound the message gives is accepted
    with pytest.raises(ConfigError, match="shorter than one time step"):
        SCENARIOS[scenario].resolve({name: 0.99 * bound})  # and it is within 1 % of one time step


def test_a_complete_parameter_file_is_a_record_and_warns_of_nothing(capsys, monkeypatch, tmp_path):
    """A study run is `--preset none --config request.yaml` with every parameter in the file: its
    inert values (a disk's star_ratio in a zip) were the study's to check (at plan), not each run's."""
    import yaml

    from driver.cli import main

    record = build(DrumParameters, SCENARIOS["drum"].preset("cohesion2d"), {"star_ratio": 1.0})  # as a study writes it
    (tmp_path / "request.yaml").write_text(yaml.safe_dump(record.model_dump()))
    (tmp_path / "some.yaml").write_text("star_ratio: 1.0\n")
    monkeypatch.chdir(tmp_path)
    assert main(["drum", "--preset", "none", "--config", "request.yaml", "--render-only", "--out", "a"]) == 0
    assert "without effect" not in capsys.readouterr().err
    assert main(["drum", "--preset", "cohesion2d", "--config", "some.yaml", "--render-only", "--out", "b"]) == 0
    assert "star_ratio (needs shape = star)" in capsys.readouterr().err
