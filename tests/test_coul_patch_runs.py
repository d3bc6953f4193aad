"""pair coul/patch in whole decks run by `lmp -in` on 1 and 2 ranks (docs/pair_coul_patch.md): the
energy of the multi-rate update's held steps, grains growing under fix adapt (rmax), two coul/patch
sub-styles under hybrid/overlay, minimize with `every K`."""

from __future__ import annotations

import numpy as np
import pytest

from tribo_common import run_lmp_deck, thermo_rows, two_bonded_grains_head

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


# ---------------------------------------------------------------- the virial

PATCH_PAIRS = "pair_style      coul/patch tp soften/radius 0.5{every}\npair_coeff      * *\n"
HYBRID_PAIRS = f"pair_style      hybrid/overlay granular coul/patch tp soften/radius 0.5{{every}}\n{GRANULAR}pair_coeff      * * coul/patch\n"
VIRIAL = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))    # LAMMPS' order: xx yy zz xy xz yz


def virial_deck(pairs: str, pressure: str, newton: str = "on", every: int = 1, steps: int = 0) -> str:
    """The bed with charged patches; thermo: the pressure tensor of `pressure` (compute pressure
    NULL ...) times the volume, i.e. that virial, and the sums of the per-atom stresses (compute
    stress/atom NULL pair), each step; the per-atom stresses of the first step in stress.0.txt."""
    moving = "velocity all create 1.0 4711 loop geom\nfix integrate all nve/sphere\ntimestep 0.002\n" if steps else ""
    return f"""newton {newton}
{BED}{pairs.format(every=f" every {every}" if every > 1 else "")}fix             tp all tribo/patch {TRIBO} presaturate yes
{moving}compute         p all pressure NULL {pressure}
compute         s all stress/atom NULL pair
compute         ssum all reduce sum c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]
variable        v equal vol
{''.join(f'variable        w{k} equal c_p[{k}]*v_v' + chr(10) for k in range(1, 7))}thermo_style    custom step {' '.join(f'v_w{k}' for k in range(1, 7))} {' '.join(f'c_ssum[{k}]' for k in range(1, 7))}
thermo_modify   norm no format float %.17g
thermo          1
dump            ds all custom {max(steps, 1) * 10} stress.*.txt id c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]
dump_modify     ds format float %.17g sort id
run             {steps}
"""


def per_atom_stress(path) -> np.ndarray:
    rows = np.loadtxt(path, skiprows=9, ndmin=2)
    return rows[np.argsort(rows[:, 0]), 1:]


@pytest.fixture
def reference_virial(bed):
    """The virial of the bed's patch forces from the pairs themselves (compute pair/local: each
    grain pair's separation and the full force on i, 1 rank), whole and per atom (half of each
    pair's to each of its grains)."""
    deck = BED + PATCH_PAIRS.format(every="") + f"""fix             tp all tribo/patch {TRIBO} presaturate yes
compute         pl all pair/local dx dy dz p1 p2 p3
compute         pa all property/local patom1 patom2
dump            dl all local 1 pairs.txt c_pa[1] c_pa[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4] c_pl[5] c_pl[6]
dump_modify     dl format float %.17g
run             0
"""
    run_ok(deck, 1, bed)
    pairs = np.loadtxt(bed / "pairs.txt", skiprows=9)
    ends, sep, force = pairs[:, :2].astype(int) - 1, pairs[:, 2:5], pairs[:, 5:8]
    v = np.stack([sep[:, a] * force[:, b] for a, b in VIRIAL], axis=1)
    per_atom = np.zeros((80, 6))
    for end in (0, 1):
        np.add.at(per_atom, ends[:, end], 0.5 * v)
    return v.sum(axis=0), per_atom


def assert_virial(rows: np.ndarray, total: np.ndarray, per_atom_path, per_atom: np.ndarray) -> None:
    scale = np.abs(total).max()
    assert scale > 0
    np.testing.assert_allclose(rows[0, 1:7], total, rtol=0, atol=1e-9 * scale)    # compute pressure
    np.testing.assert_allclose(rows[0, 7:13], -total, rtol=0, atol=1e-9 * scale)    # sum of stress/atom
    np.testing.assert_allclose(-per_atom_stress(per_atom_path), per_atom, rtol=0, atol=1e-9 * np.abs(per_atom).max())


@pytest.mark.parametrize("newton", ["on", "off"])
@pytest.mark.parametrize("nprocs", [1, 2])
def test_the_virial_is_that_of_the_grain_pairs(bed, reference_virial, newton, nprocs):
    """docs/pair_coul_patch.md, "Output info": the global virial (compute pressure) and the per-atom
    virial (compute stress/atom) of the patch forces are sum over grain pairs of (x_i - x_j) (x) F_ij,
    half of each pair's to each grain, with newton on (F dot r) and off, on 1 and 2 ranks."""
    total, per_atom = reference_virial
    rows = run_ok(virial_deck(PATCH_PAIRS, "pair", newton), nprocs, bed)
    assert_virial(rows, total, bed / "stress.0.txt", per_atom)


@pytest.mark.parametrize("newton", ["on", "off"])
def test_the_sub_style_reports_its_own_virial_under_hybrid(bed, reference_virial, newton):
    """compute pressure ... pair/hybrid coul/patch: the virial of coul/patch alone under hybrid/overlay
    with granular (LAMMPS then asks the sub-style for it, not for F dot r), on 2 ranks."""
    total, _ = reference_virial
    rows = run_ok(virial_deck(HYBRID_PAIRS, "pair/hybrid coul/patch", newton), 2, bed)
    np.testing.assert_allclose(rows[0, 1:7], total, rtol=0, atol=1e-9 * np.abs(total).max())


@pytest.mark.parametrize("newton,nprocs", [("on", 1), ("on", 2), ("off", 2)])
def test_held_steps_report_the_virial_of_the_held_forces(bed, reference_virial, newton, nprocs):
    """docs/pair_coul_patch.md, "Multi-rate update": with `every 3` the virial of a held step, global
    and per atom, is that of the preceding refresh (steps 0, 3, 6), as its energy is; the first
    refresh's is that of the grain pairs at the start. Moving grains, so the refreshes differ."""
    total, per_atom = reference_virial
    rows = run_ok(virial_deck(PATCH_PAIRS, "pair", newton, every=3, steps=7), nprocs, bed)
    assert list(rows[:, 0].astype(int)) == list(range(8))
    assert_virial(rows, total, bed / "stress.0.txt", per_atom)
    for refresh in (0, 3, 6):
        held = rows[refresh:refresh + 3, 1:]
        assert (held == held[0]).all(), held
    assert not np.allclose(rows[3, 1:7], rows[0, 1:7])    # the refreshes differ
    np.testing.assert_allclose(rows[:, 7:13], -rows[:, 1:7], rtol=1e-12, atol=1e-12 * np.abs(rows[:, 1:7]).max())


# ---------------------------------------------------------------- bonded grains (special_bonds coul)

def bonded_pair_deck(special: str) -> str:
    """Two charged grains 1.5 diameters apart joined by a bond: pe, the Coulomb energy of compute
    pair/local (single()), the force on grain 1."""
    return "units lj\n" + two_bonded_grains_head("sphere", (1, 5.5), 1.0, 1.0) + f"""special_bonds   {special}
create_bonds    single/bond 1 1 2
pair_style      hybrid/overlay granular coul/patch tp rcut/diameter 2
{GRANULAR}pair_coeff      * * coul/patch
fix             tp all tribo/patch {TRIBO} presaturate yes
compute         pl all pair/local eng
compute         plsum all reduce sum c_pl inputs local
variable        fx1 equal fx[1]
thermo_style    custom step pe c_plsum v_fx1
thermo_modify   norm no format float %.15g
run             0
"""


@pytest.mark.parametrize("nprocs", [1, 2])
def test_bonded_grains_follow_the_special_bonds_coul_factor(bed, nprocs):
    """docs/pair_coul_patch.md, "Restrictions": the patch forces of a bonded grain pair are whole
    with special_bonds coul 1 and off with coul 0 (energy, compute pair/local and forces all 0), as
    LAMMPS' Coulomb styles weigh bonded pairs; a factor between is refused with one line."""
    whole = run_ok(bonded_pair_deck("lj 1 1 1 coul 1 1 1"), nprocs, bed)[0]
    assert whole[1] < 0 and abs(whole[2] - whole[1]) < 1e-12 * abs(whole[1]) and whole[3] != 0, whole
    off = run_ok(bonded_pair_deck("lj 1 1 1 coul 0 1 1"), nprocs, bed)[0]
    assert list(off[1:]) == [0.0, 0.0, 0.0], off
    proc, log = run_lmp_deck(bonded_pair_deck("lj 1 1 1 coul 0.5 1 1"), nprocs, bed)
    assert proc.returncode != 0
    assert "special_bonds coul factors must be 0 or 1, got 0.5 for 1-2" in proc.stdout + log
