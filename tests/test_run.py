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
