"""Contact memory through renumbering of atom IDs (docs/fix_tribo_patch.md, "Patch keys";
docs/fix_tribo_trapped.md, docs/fix_tribo_condenser.md): a contact that goes on while LAMMPS
renumbers the atoms (`reset_atoms id`, with and without `sort yes`, `delete_atoms ... compress
yes`) is the same contact, as pair granular's history is: no charge moves that would not have
moved without the renumbering.

The beds are static (no integrator): every contact exists from the first step to the last, so
each makes its onset exchange once (tribo/trapped, tribo/patch under `rule onset`) or moves
charge only while its area grows (tribo/condenser: once). Each deck is run for real with `lmp -in`
on 1 and 2 ranks; the transfer count after the second run must equal the one of the same deck
without the renumbering (for the deletion: with `compress no`), and be the same on 1 and 2 ranks.
The same beds also check that pairs `neigh_modify exclude` leaves out never charge
(docs/fix_tribo_patch.md, "Clumps and exclusions").
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from tribo_common import two_bonded_grains_head

LMP = Path(sys.executable).parent / "lmp"
MPIRUN = Path(sys.executable).parent / "mpirun"

# 4 x 4 x 4 grains, periodic, each touching its 6 neighbours: 192 contacts; the upper half is
# created first, so sorting by position renumbers most of the grains
BED = """
atom_style hybrid sphere charge
atom_modify map array
boundary p p p
comm_modify vel yes
lattice sc {lattice} origin 0.5 0.5 0.5
region box block 0 4 0 4 0 4
region upper block 0 4 0 4 2 4
region lower block 0 4 0 4 0 2
region hole sphere 1.5 1.5 2.5 0.2 units lattice
region bottom block 0 4 0 4 0 1
create_box 2 box
create_atoms 1 region upper
create_atoms 1 region lower
{types}
set group all diameter {diameter}
set group all density {density}
pair_style granular
pair_coeff * * hooke {kn} 0.7 tangential linear_history {kt} 0.0 0.6 damping coeff_restitution
"""

SI = dict(lattice=0.00095, diameter=0.001, density=2500, kn=200.0, kt=57.1)
LJ = dict(lattice=1.0 / 0.95 ** 3, diameter=1.0, density=1.0, kn=200.0, kt=57.1)

MODELS = {
    "trapped": ("units si", SI, "", "fix tc all tribo/trapped rho_H 2e7 2e7 e_q 4e-11", 60),
    # the bottom layer of another material: its neighbours charge, the middle layer does not, so
    # a contact between them seen as new again would move charge
    "condenser": ("units si", SI, "set region bottom type 2", "fix tc all tribo/condenser work_function 4.5 5.0 z0 5e-8", 60),
    "patch": ("units lj", LJ, "", "fix tc all tribo/patch npatch 8 p 0.5 dq 0.01 qmax_count 10 seed 4711 "
              "electrostatics no", 4),
}

RENUMBER = {
    "reset sort": ("reset_atoms id sort yes", ""),
    "reset": ("reset_atoms id", ""),
    "delete compress": ("delete_atoms region hole compress yes", "delete_atoms region hole compress no"),
}

REPORT = """
variable ntr equal f_tc[3]
variable ncon equal f_tc[4]
variable idz equal z[{probe}]
thermo_style custom step f_tc[3] f_tc[4]
thermo 1
run {steps}
print "FIRST ${{ntr}} ${{ncon}}"
{between}
print "PROBE ${{idz}}"
run {steps}
print "SECOND ${{ntr}} ${{ncon}}"
"""


def deck(model: str, between: str, prefix: str = "") -> str:
    units, bed, types, fix, steps = MODELS[model]
    # atom 1 is in the upper half; after sorting by position its ID names a grain of the lower half
    return "\n".join([units, prefix, BED.format(types=types, **bed), fix,
                      REPORT.format(steps=steps, between=between, probe=1)])


def run_deck(tmp_path: Path, name: str, text: str, nprocs: int) -> dict:
    folder = tmp_path / f"{name}_{nprocs}"
    folder.mkdir()
    (folder / "in.bed").write_text(text)
    cmd = [str(LMP), "-in", "in.bed", "-log", "log.lammps"]
    if nprocs > 1:
        cmd = [str(MPIRUN), "-np", str(nprocs), *cmd]
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    first = re.search(r"^FIRST (\S+) (\S+)$", out, re.M)
    second = re.search(r"^SECOND (\S+) (\S+)$", out, re.M)
    probe = re.search(r"^PROBE (\S+)$", out, re.M)
    return {"first": float(first[1]), "contacts": float(first[2]), "second": float(second[1]),
            "contacts_after": float(second[2]), "probe_z": float(probe[1])}


@pytest.mark.parametrize("renumber", list(RENUMBER))
@pytest.mark.parametrize("model", list(MODELS))
def test_renumbered_contacts_are_the_same_contacts(tmp_path, model, renumber):
    command, reference = RENUMBER[renumber]
    got = {}
    for nprocs in (1, 2):
        ref = run_deck(tmp_path, "reference", deck(model, reference), nprocs)
        new = run_deck(tmp_path, "renumbered", deck(model, command), nprocs)
        assert ref["first"] > 0                               # the bed charged
        assert ref["contacts"] == 192
        assert new["first"] == ref["first"]
        # a static bed: the renumbering moved no grain and made no new contact ...
        assert new["contacts_after"] == ref["contacts_after"]
        # ... so no transfer may follow that would not have followed without it
        assert new["second"] == ref["second"], (
            f"{nprocs} rank(s): {new['second'] - new['first']:g} transfers after `{command}`, "
            f"{ref['second'] - ref['first']:g} without")
        got[nprocs] = new
    assert got[1]["second"] == got[2]["second"]               # rank-independent


@pytest.mark.parametrize("model", list(MODELS))
def test_renumbering_under_comm_style_tiled_after_balance(tmp_path, model):
    # the fix's communication (keys to the ghosts, the round's keys) through CommTiled after rcb
    # balancing, then IDs are renumbered
    tiled = "newton off\ncomm_style tiled"
    ref = run_deck(tmp_path, "reference", deck(model, "balance 1.0 rcb", tiled), 2)
    new = run_deck(tmp_path, "renumbered", deck(model, "balance 1.0 rcb\nreset_atoms id sort yes", tiled), 2)
    assert ref["first"] > 0 and new["contacts_after"] == ref["contacts_after"] == 192
    assert new["second"] == ref["second"]


@pytest.mark.parametrize("model", list(MODELS))
def test_sorting_renumbers_the_bed(tmp_path, model):
    # the premise of the test above: reset_atoms id sort yes gives atom 1 to another grain
    # (atom 1 is created in the upper half, z > 2 lattice spacings)
    units, bed, *_ = MODELS[model]
    a = (1.0 / bed["lattice"]) ** (1 / 3) if units == "units lj" else bed["lattice"]
    res = run_deck(tmp_path, "probe", deck(model, "reset_atoms id sort yes"), 1)
    assert res["probe_z"] < 2 * a


RESTARTED = """
{units}
atom_modify map array
read_restart ../bed.restart
pair_style granular
pair_coeff * * hooke {kn} 0.7 tangential linear_history {kt} 0.0 0.6 damping coeff_restitution
comm_modify vel yes
{fix}
variable ntr equal f_tc[3]
variable ncon equal f_tc[4]
variable idz equal z[1]
thermo_style custom step f_tc[3] f_tc[4]
run 0
print "FIRST ${{ntr}} ${{ncon}}"
reset_atoms id
print "PROBE ${{idz}}"
run {steps}
print "SECOND ${{ntr}} ${{ncon}}"
"""


@pytest.mark.parametrize("model", list(MODELS))
def test_keys_survive_a_restart_on_another_rank_count(tmp_path, model):
    # renumbered, written on 2 ranks after the onsets, read on 1, renumbered again: the restored
    # contacts are the same contacts (the grain keys come from the restart file: keys taken from
    # the IDs at read_restart would not match the partners the memory names)
    units, bed, _, fix, steps = MODELS[model]
    written = run_deck(tmp_path, "written", deck(model, "reset_atoms id sort yes\nwrite_restart ../bed.restart"), 2)
    text = RESTARTED.format(units=units, fix=fix, steps=steps, **bed)
    read = run_deck(tmp_path, "read", text, 1)
    assert read["first"] == written["first"] > 0
    assert read["contacts_after"] == 192
    assert read["second"] == read["first"]          # no onset again, no growth from zero


REFILL = """delete_atoms region hole compress yes
create_atoms 1 single 1.5 1.5 2.5
set region hole diameter 0.001
set region hole density 2500"""


@pytest.mark.parametrize("nprocs", [1, 2])
def test_a_grain_created_after_renumbering_makes_new_contacts(tmp_path, nprocs):
    # a grain is deleted (IDs compressed, so the largest ID is free again) and one created in its
    # place, which takes that ID: it gets a key of its own, its 6 contacts are new and make their
    # onset exchange once, every other contact goes on
    res = run_deck(tmp_path, "refill", deck("trapped", REFILL), nprocs)
    assert res["first"] == 192
    assert res["contacts_after"] == 192
    assert res["second"] == 192 + 6


# ----------------------------------------------------------------------------- neigh_modify exclude

EXCLUDE = {
    "type": "neigh_modify exclude type 1 2",
    "group": "group low region lower\ngroup high region upper\nneigh_modify exclude group low high",
}


@pytest.mark.parametrize("model", list(MODELS))
def test_pairs_excluded_from_the_neighbour_lists_do_not_charge(tmp_path, model):
    """The same beds, their upper half of type 2: the 32 contacts across the two interfaces (the
    bed is periodic) are excluded from LAMMPS' neighbour lists (by type, or by group), so pair
    granular never sees them and the fixes must not charge them either: 160 contacts are left,
    the same on 1 and 2 ranks."""
    units, bed, _, fix, steps = MODELS[model]

    def run(name: str, exclusion: str, nprocs: int) -> dict:
        text = "\n".join([units, BED.format(types="set region upper type 2", **bed), exclusion, fix,
                          REPORT.format(steps=steps, between="", probe=1)])
        return run_deck(tmp_path, name, text, nprocs)

    every = run("all", "", 1)
    assert every["contacts"] == 192
    by_type = [run("type", EXCLUDE["type"], nprocs) for nprocs in (1, 2)]
    by_group = run("group", EXCLUDE["group"], 1)
    for got in (*by_type, by_group):
        assert got["contacts"] == 160
        if model != "condenser":  # (the condenser charges only across the two materials)
            assert 0 < got["first"] < every["first"]
    assert by_type[0] == by_type[1] and by_group["first"] == by_type[0]["first"]


# two touching grains (types 1 and 2, so that tribo/condenser charges them too) in an atom style
# with bonds, for the pairs pair granular leaves out through bonds or neigh_modify include
def two_grains(setup: str, bed: dict) -> str:
    return (two_bonded_grains_head("sphere charge", (2, 4.95), bed["diameter"], bed["density"]) + setup + "\n"
            + f"pair_style granular\npair_coeff * * hooke {bed['kn']} 0.7 tangential linear_history {bed['kt']} 0.0 0.6 "
            "damping coeff_restitution\n")


LEFT_OUT = {    # setup -> whether pair granular sees the contact (and so the grains may charge)
    "bonded, special_bonds lj 0 (not listed)": ("special_bonds lj 0 1 1 coul 0 1 1\ncreate_bonds single/bond 1 1 2", False),
    "bonded, special_bonds lj 0 coul 1 (listed, lj factor 0)": ("special_bonds lj 0 1 1 coul 1 1 1\ncreate_bonds single/bond 1 1 2", False),
    "bonded, special_bonds lj 1": ("special_bonds lj 1 1 1 coul 1 1 1\ncreate_bonds single/bond 1 1 2", True),
    "neigh_modify include of one grain": ("group inc id 1\natom_modify first inc\nneigh_modify include inc", False),
    "neigh_modify include of both": ("group inc id 1 2\natom_modify first inc\nneigh_modify include inc", True),
}


@pytest.mark.parametrize("setup", list(LEFT_OUT))
@pytest.mark.parametrize("model", list(MODELS))
def test_pairs_pair_granular_leaves_out_do_not_charge(tmp_path, model, setup):
    """Two touching grains whose contact pair granular never sees (bonded with a special_bonds lj
    factor 0, whether LAMMPS lists the pair with its special bits or not at all; only one of them in
    the neigh_modify include group) are no contact for the fix and never charge; the same grains
    with the contact seen are one. On 1
    and 2 ranks (the grains on different ranks: the bond seen from the owned grain's list)."""
    units, bed, _, fix, steps = MODELS[model]
    commands, seen = LEFT_OUT[setup]
    lattice = bed["lattice"]    # the grains' spacing scales with the bed's
    text = "\n".join([units, f"lattice sc {lattice}", two_grains(commands, bed), fix,
                       REPORT.format(steps=steps, between="", probe=1)])
    for nprocs in (1, 2):
        got = run_deck(tmp_path, "two", text, nprocs)
        assert got["contacts"] == (1 if seen else 0), (nprocs, got)    # the fix's count (f_tc[4])
        if not seen:
            assert got["first"] == 0, (nprocs, got)


# four grains in a row, apart, with fix tribo/patch (keys: their IDs), for the tests of keys of
# inserted grains
FOUR_GRAINS = """units lj
atom_style hybrid sphere charge
atom_modify map array
boundary p p p
comm_modify vel yes
region box block 0 10 0 4 0 4
create_box 1 box
create_atoms 1 single 8.5 2 2
create_atoms 1 single 6.5 2 2
create_atoms 1 single 4.5 2 2
create_atoms 1 single 2.5 2 2
set group all diameter 1.0
set group all density 1.0
pair_style granular
pair_coeff * * hooke 200 0.7 tangential linear_history 57.1 0 0.6 damping coeff_restitution
fix tc all tribo/patch npatch 8 p 0.5 dq 0.01 qmax_count 10 seed 4711 electrostatics no
"""
END_MARKS = 'print "FIRST 0 0"\nprint "PROBE 0"\nprint "SECOND 0 0"\n'    # what run_deck reads


def keys_in(path: Path) -> dict[int, int]:
    """grain ID -> key (fix tribo/patch per-atom column 7) of a write_dump ... id f_tc[7]"""
    rows = path.read_text().splitlines()[9:]
    return {int(tag): int(float(key)) for tag, key in (row.split() for row in rows)}


def test_a_grain_inserted_with_a_freed_id_gets_a_key_of_its_own(tmp_path):
    """After a deletion with compress and a renumbering, keys no longer follow the IDs; fix
    evaporate then frees the highest ID during the run and fix deposit gives it again: the new
    grain's key (per-atom column 7) must be above every other key, not the key of a living grain
    (two grains with one key would be taken for one grain's periodic images and never touch)."""
    text = FOUR_GRAINS + """group first id 1
delete_atoms group first compress yes
reset_atoms id sort yes
region evap block 5.5 7.5 0 4 0 4
region ins block 8 9 1.5 2.5 1.5 2.5
fix ev all evaporate 1 1 evap 38
fix dep all deposit 1 1 1000 12345 region ins near 0.9 id max
run 2
write_dump all custom keys.txt id f_tc[7] modify sort id
"""
    run_deck(tmp_path, "inserted", text + END_MARKS, 1)
    keys = keys_in(tmp_path / "inserted_1" / "keys.txt")
    assert len(keys) == 3 and len(set(keys.values())) == 3, keys
    assert keys[3] > max(keys[1], keys[2]), keys  # the inserted grain (ID 3 again)


def test_no_key_is_given_twice_across_runs(tmp_path):
    """A grain fix deposit inserts in one run and that is deleted before the next keeps its key out
    of use: the grain the next run inserts (with the same, freed ID) gets another key, so no
    memory of the deleted grain's contacts can attach to it."""
    text = FOUR_GRAINS + """region ins block 0.5 1.5 1.5 2.5 1.5 2.5
fix dep all deposit 1 1 1 12345 region ins near 0.9 id max
run 2
write_dump all custom first.txt id f_tc[7] modify sort id
group inserted id 5
delete_atoms group inserted
unfix dep
fix dep2 all deposit 1 1 1 54321 region ins near 0.9 id max
run 2
write_dump all custom second.txt id f_tc[7] modify sort id
"""
    run_deck(tmp_path, "again", text + END_MARKS, 1)
    first, second = keys_in(tmp_path / "again_1" / "first.txt"), keys_in(tmp_path / "again_1" / "second.txt")
    assert sorted(first) == sorted(second) == [1, 2, 3, 4, 5]
    assert second[5] != first[5] and second[5] > max(first.values()), (first, second)


@pytest.mark.parametrize("nprocs", [1, 2])
def test_a_restart_written_mid_run_keeps_the_keys_given_in_that_run(tmp_path, nprocs):
    """A grain fix deposit inserts and fix evaporate deletes within one run, before a restart
    written during that run (`restart N`): the grain inserted after reading the restart gets a key
    above the deleted grain's, whose key stays out of use (its contacts may be remembered)."""
    first = FOUR_GRAINS + """region ins block 0.5 1.5 1.5 2.5 1.5 2.5
fix dep all deposit 1 1 1 12345 region ins near 0.9 id max
fix ev all evaporate 2 1 ins 38
dump keys all custom 1 keys.*.txt id f_tc[7]
dump_modify keys sort id
restart 3 mid.restart
run 3
"""
    run_deck(tmp_path, "mid", first + END_MARKS, nprocs)
    folder = tmp_path / f"mid_{nprocs}"
    inserted = keys_in(folder / "keys.1.txt")
    assert sorted(inserted) == [1, 2, 3, 4, 5] and sorted(keys_in(folder / "keys.3.txt")) == [1, 2, 3, 4]
    second = f"""read_restart {folder / 'mid.restart.3'}
comm_modify vel yes
fix tc all tribo/patch npatch 8 p 0.5 dq 0.01 qmax_count 10 seed 4711 electrostatics no
region ins block 0.5 1.5 1.5 2.5 1.5 2.5
fix dep2 all deposit 1 1 1 54321 region ins near 0.9 id max
run 2
write_dump all custom after.txt id f_tc[7] modify sort id
"""
    run_deck(tmp_path, "after", second + END_MARKS, nprocs)
    after = keys_in(tmp_path / f"after_{nprocs}" / "after.txt")
    assert sorted(after) == [1, 2, 3, 4, 5]
    assert after[5] > inserted[5], (inserted, after)
