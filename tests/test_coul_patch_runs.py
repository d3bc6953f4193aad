"""pair coul/patch in whole decks run by `lmp -in` on 1 and 2 ranks (docs/pair_coul_patch.md): the
energy of the multi-rate update's held steps, grains growing under fix adapt (rmax), two coul/patch
sub-styles under hybrid/overlay, minimize with `every K`."""

from __future__ import annotations

import numpy as np
import pytest

from tribo_common import run_lmp_deck, thermo_rows

# 80 grains of two sizes on a cubic lattice in a periodic box (the review's d3.data), written once on
# 1 rank (create_atoms numbers the grains by rank, set type/fraction draws by rank) and read by every deck
MAKE_BED = """units           lj
atom_style      sphere
boundary        p p p
comm_modify     vel yes
lattice         sc 0.95 origin 0.5 0.5 0.5
region          box block 0 5 0 4 0 4
create_box      2 box
create_atoms    1 box
group           big id 2:80:3
set             group big type 2
set             type 1 diameter 1.0
set             type 2 diameter 1.3
set             type * density 1.0
write_data      bed.data
"""
BED = """units           lj
atom_style      sphere
comm_modify     vel yes
read_data       bed.data
"""
GRANULAR = "pair_coeff      * * granular hooke 2000.0 0.3 tangential linear_history 571.4 0.3 0.5 damping mass_velocity\n"
TRIBO = "npatch 8 p 0.5 dq 0.05 qmax_count 10 seed 4711"


@pytest.fixture
def bed(tmp_path):
    """a folder with bed.data"""
    run_ok(MAKE_BED, 1, tmp_path)
    return tmp_path


def run_ok(deck: str, nprocs: int, folder) -> np.ndarray:
    """The deck's thermo rows (all runs) after checking that it ran."""
    proc, log = run_lmp_deck(deck, nprocs, folder)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return np.array(thermo_rows(log))


# ---------------------------------------------------------------- multi-rate: the held steps' energy

def multirate_deck(thermo_every: int) -> str:
    return BED + f"""velocity        all create 1.0 4711 loop geom
pair_style      hybrid/overlay granular coul/patch tp soften/radius 0.5 every 3
{GRANULAR}pair_coeff      * * coul/patch
fix             tp all tribo/patch {TRIBO} presaturate yes
fix             integrate all nve/sphere
timestep        0.002
compute         cp all pair coul/patch
compute         peratom all pe/atom pair
compute         peratom_sum all reduce sum c_peratom
thermo_style    custom step pe c_cp c_peratom_sum
thermo_modify   norm no format float %.15g
thermo          {thermo_every}
run             24
"""


@pytest.mark.parametrize("nprocs", [1, 2])
def test_held_steps_report_the_energy_of_the_held_forces(bed, nprocs):
    """docs/pair_coul_patch.md, "Multi-rate update": with `every 3` the energy (pe and compute pair) on
    a held step is that of the preceding refresh (steps 0, 3, 6, ...), whether or not the refresh step
    itself was an output step, and so are the per-atom energies (compute pe/atom): thermo every step and thermo every 2 (refresh steps 3, 9, ... not
    output, their held steps 4, 10, ... are) give the same values at their common steps. Moving
    grains, so the refreshes differ; the same on 1 and 2 ranks as on 1."""
    every_step = run_ok(multirate_deck(1), nprocs, bed)
    steps = every_step[:, 0].astype(int)
    assert list(steps) == list(range(25))
    energy = every_step[:, 1]
    assert np.array_equal(every_step[:, 1], every_step[:, 2])    # pe is the Coulomb energy alone
    refresh = energy[steps - steps % 3]
    assert np.array_equal(energy, refresh)
    assert np.all(energy != 0.0)
    assert len(set(energy[::3])) == len(energy[::3])    # the grains moved: every refresh its own energy
    # the per-atom energies (compute pe/atom) are held with the forces: they add up to pe on every step
    assert np.allclose(every_step[:, 3], energy, rtol=1e-12, atol=0)
    every_other = run_ok(multirate_deck(2), nprocs, bed)
    assert list(every_other[:, 0].astype(int)) == list(range(0, 25, 2))
    assert np.array_equal(every_other[:, 1:], every_step[::2, 1:])
    if nprocs == 2:
        serial = run_ok(multirate_deck(1), 1, bed)
        assert np.allclose(every_step[:, 1:], serial[:, 1:], rtol=1e-9, atol=0)


# ---------------------------------------------------------------- minimize with every K

def minimize_deck(every: int) -> str:
    return BED + f"""pair_style      coul/patch tp soften/radius 0.5 every {every}
pair_coeff      * *
fix             tp all tribo/patch {TRIBO} presaturate yes
thermo_style    custom step pe fnorm
thermo_modify   norm no format float %.15g
thermo          10
minimize        0 1e-6 50 1000
"""


@pytest.mark.parametrize("nprocs", [1, 2])
def test_minimize_with_every_k_computes_fresh_forces(bed, nprocs):
    """docs/pair_coul_patch.md, "Multi-rate update": minimize computes fresh patch forces at every
    call, so with `every 3` it takes the path of `every 1` and reaches the same energy (held forces
    would not follow the line search: it stopped after one iteration)."""
    rows = {every: run_ok(minimize_deck(every), nprocs, bed) for every in (1, 3)}
    start, end = rows[1][0], rows[1][-1]
    assert end[0] > 10 and end[1] < start[1] - 1.0, (start, end)    # the minimizer went somewhere
    assert np.allclose(rows[3][-1], end, rtol=1e-9, atol=0), (rows[3][-1], end)
    if nprocs == 2:
        serial = run_ok(minimize_deck(3), 1, bed)
        assert np.allclose(serial[-1], end, rtol=1e-6, atol=0), (serial[-1], end)


# ---------------------------------------------------------------- two coul/patch sub-styles

def two_fix_deck(pairs: str, fixes=("tpa g1", "tpb g2")) -> str:
    tribo = "".join(f"fix             {fix} tribo/patch {TRIBO}\n" for fix in fixes)
    return BED + f"""velocity        all create 1.0 4711 loop geom
group           g1 type 1
group           g2 type 2
pair_style      hybrid/overlay granular {pairs}
{GRANULAR}pair_coeff      * * coul/patch 1
pair_coeff      * * coul/patch 2
{tribo}fix             integrate all nve/sphere
timestep        0.002
compute         ca all pair coul/patch 1
compute         cb all pair coul/patch 2
thermo_style    custom step ke pe f_tpa[1] f_tpa[3] f_tpb[1] f_tpb[3] c_ca c_cb
thermo_modify   norm no format float %.15g
thermo          100
run             300
"""


def test_two_coul_patch_sub_styles_each_find_their_fix(bed):
    """docs/fix_tribo_patch.md, Restrictions: under hybrid/overlay two coul/patch sub-styles, one per
    fix tribo/patch on its own group; each fix finds the sub-style naming it, both groups charge and
    both sub-styles have energy, the same on 1 and 2 ranks. A fix no sub-style names is still named
    in the error, and two sub-styles naming one fix are refused."""
    pairs = "coul/patch tpa soften/radius 0.5 coul/patch tpb soften/radius 0.5"
    rows = {n: run_ok(two_fix_deck(pairs), n, bed) for n in (1, 2)}
    last = rows[1][-1]
    assert last[4] > 0 and last[6] > 0, last    # transfers in both groups
    assert last[7] != 0 and last[8] != 0, last    # both sub-styles' Coulomb energy
    assert np.isclose(last[2], last[7] + last[8], rtol=1e-12), last    # pe: granular has no energy
    assert np.allclose(rows[2], rows[1], rtol=1e-7, atol=1e-12), (rows[1], rows[2])
    proc, log = run_lmp_deck(two_fix_deck("coul/patch tpa coul/patch tpa"), 1, bed)
    assert proc.returncode != 0 and "Fix tribo/patch tpa: 2 pair coul/patch sub-styles name it" in log, log[-2000:]
    proc, log = run_lmp_deck(two_fix_deck("coul/patch tpa coul/patch tpx", ("tpa g1", "tpb g2", "tpx g2")), 1, bed)
    assert proc.returncode != 0 and "Fix tribo/patch tpb needs its companion pair style" in log, log[-2000:]


# ---------------------------------------------------------------- growing grains: rmax

def growing_deck(options: str) -> str:
    """two grains whose diameter grows from 1 to 2 in 10 steps (fix adapt), then `run 0`"""
    return f"""units           lj
atom_style      sphere 1
boundary        f f f
comm_modify     vel yes
region          box block -5 5 -5 5 -5 5
create_box      1 box
create_atoms    1 single -1.5 0 0
create_atoms    1 single  1.5 0 0
set             type 1 diameter 1.0
set             type 1 density 1.0
pair_style      coul/patch tp {options}
pair_coeff      * *
fix             tp all tribo/patch npatch 8 p 0.5 dq 1.0 qmax_count 1 seed 4711 presaturate yes
variable        d equal 1.0+1.0*step/10
fix             ad all adapt 1 atom diameter v_d reset no
timestep        0.001
thermo_style    custom step v_d pe
thermo_modify   norm no format float %.15g
thermo          5
run             10
run             0
"""


@pytest.mark.parametrize("nprocs", [1, 2])
def test_grains_growing_past_the_cutoff_need_rmax(tmp_path, nprocs):
    """docs/pair_coul_patch.md, keyword rmax: the neighbour cut-off is sized for the largest radius at
    the start of the run; a grain growing past it (fix adapt) stops the run with an error naming
    rmax, since its patch pairs would be lost silently. With rmax covering the growth the energy at
    the end of the run is that of a `run 0` recomputation, and nonzero."""
    proc, log = run_lmp_deck(growing_deck(""), nprocs, tmp_path)
    assert proc.returncode != 0
    assert "Pair coul/patch: grain" in proc.stdout + log and "use the pair_style keyword rmax" in proc.stdout + log
    rows = run_ok(growing_deck("rmax 1.0"), nprocs, tmp_path)
    assert rows[-2][0] == rows[-1][0] == 10 and rows[-1][1] == 2.0
    assert rows[-2][2] != 0.0 and np.isclose(rows[-2][2], rows[-1][2], rtol=1e-12, atol=0), rows


@pytest.mark.parametrize("word", ["0", "-1", "inf", "big"])
def test_a_bad_rmax_is_one_error_naming_the_keyword_and_range(lmp, word):
    lmp.commands_string("units lj\natom_style sphere\nregion box block 0 4 0 4 0 4\ncreate_box 1 box\n")
    with pytest.raises(Exception, match=r"Pair coul/patch: rmax \(distance units\) must be a finite number in \(0, "):
        lmp.command(f"pair_style coul/patch tp rmax {word}")
