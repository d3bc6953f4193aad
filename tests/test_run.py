"""The deck runner: chunked runs behave as one `run` command, including `upto` and `fix halt`."""

from __future__ import annotations

from driver.run import deck_commands, execute_deck

DECK = """
units           lj
atom_style      atomic
atom_modify     map array
region          box block 0 5 0 5 0 5
create_box      1 box
create_atoms    1 single 2.5 2.5 2.5
mass            1 1.0
velocity        all set 1.0 0 0
fix             move all nve
variable        far equal x[1]>3.5
{halt}
run             {steps}{upto}
variable        after equal 42
"""


def test_continuation_lines_are_joined_and_comments_dropped():
    commands = deck_commands("# c\nfix a all &\n   nve\n\nrun 5\n")
    assert [c.split() for c in commands] == [["fix", "a", "all", "nve"], ["run", "5"]]


def test_chunked_run_reaches_every_step_and_time_dependent_fixes_see_one_run(lmp):
    execute_deck(lmp, DECK.format(halt="", steps=1000, upto=""), chunk=128)
    assert lmp.get_thermo("step") == 1000
    assert lmp.extract_variable("after") == 42


def test_upto_counts_to_the_given_step(lmp):
    lmp.command("reset_timestep 0")
    execute_deck(lmp, DECK.format(halt="", steps=700, upto=" upto"), chunk=100)
    assert lmp.get_thermo("step") == 700


def test_a_halted_run_ends_the_run_command_and_the_deck_goes_on(lmp):
    # x goes 2.5 -> 3.5 at t = 1 (dt 0.005: step 200); checked every 10 steps
    halt = "fix stop all halt 10 v_far == 1 error continue message no"
    execute_deck(lmp, DECK.format(halt=halt, steps=5000, upto=""), chunk=64)
    assert 200 <= lmp.get_thermo("step") <= 210
    assert lmp.extract_variable("after") == 42


IDLE_WAIT = """
import time
from mpi4py import MPI
from driver.session import wait_idle

comm = MPI.COMM_WORLD
comm.Barrier()
wall, cpu = time.perf_counter(), time.process_time()
if comm.Get_rank() == 0:
    time.sleep(2.0)  # rank 0 busy elsewhere (the analysis), the other rank waiting for it
wait_idle(comm)
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
if comm.Get_rank() == 1:
    print(f"{wall:.3f} {cpu:.3f}")
"""


def test_the_other_ranks_sleep_while_rank_0_analyses(mpi_python):
    """run_scenario's wait for rank 0's analysis: an MPI barrier spins a core at full speed for as
    long as rank 0 works (its CPU time equals the wait); wait_idle sleeps through it."""
    wall, cpu = map(float, mpi_python(IDLE_WAIT, nprocs=2).stdout.split())
    assert wall >= 1.9  # it did wait for rank 0
    assert cpu < 0.3 * wall, (wall, cpu)
