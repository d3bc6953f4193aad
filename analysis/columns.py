"""Column names of the fixes' global vectors as the analysis reads them (one place).

- `fix tribo/patch` (docs/fix_tribo_patch.md, "Output"; the same for fix tribo/condenser and fix
  tribo/trapped): a global vector of 7 + 2 N_types values,
  logged by `fix ave/time ... f_tribo[*] file charge.dat` (templates/base.lmp.j2), one row per
  record: the step, then the vector.
- `fix tribo/wall` (docs/fix_tribo_wall.md, "Output"): a global vector of 11 values, logged to
  wall_charge.dat (templates/wall.j2), and the bookkeeping the deck prints at its last step to
  wall_final.json (`wall_bookkeeping`).
"""

from __future__ import annotations

# charge.dat: step, then fix tribo/patch's vector: |Q| sum, net Q, transfers, contacts, then per type
PATCH_COLUMNS = ["step", "Q_abs", "Q_net", "transfers", "contacts"]
PATCH_FIXED = len(PATCH_COLUMNS) - 1  # the vector's values before the per-type ones (4)


def patch_type_columns(n_types: int) -> list[str]:
    """The per-type values after PATCH_COLUMNS: the net charge of each type, then its |Q| sum."""
    types = range(1, n_types + 1)
    return [f"Q_net_type{t}" for t in types] + [f"Q_abs_type{t}" for t in types]


# after the per-type values (the vector's last three): grain-grain and grain-wall transfers (their
# sum is `transfers`), the charge the walls took (grounded walls: what went to ground)
TRANSFER_COLUMNS = ["transfers_grain_grain", "transfers_grain_wall", "Q_walls_taken"]


def patch_log_columns(n_values: int) -> list[str]:
    """Names of the columns of a charge.dat row of `n_values` columns: step + 4 + 2 N_types +
    TRANSFER_COLUMNS (an odd count), or step + 4 + 2 N_types (even: a run made before the fixes
    counted grain-wall transfers apart; `transfers` then is grain-grain only)."""
    extra = TRANSFER_COLUMNS if (n_values - len(PATCH_COLUMNS)) % 2 else []
    types = (n_values - len(PATCH_COLUMNS) - len(extra)) // 2
    return PATCH_COLUMNS + patch_type_columns(types) + extra


# wall_charge.dat: step, then fix tribo/wall's vector
WALL_COLUMNS = ["step", "Q_wall", "Q_grains", "Q_sum", "transfers", "contacts", "n_patches", "patch_area",
                "Fx", "Fy", "Fz", "energy"]

# wall_final.json: what the deck prints at the last step (templates/wall.j2 wall_bookkeeping)
WALL_FINAL_KEYS = ("step", "Q_wall", "Q_grains", "transfers_grain_wall", "transfers_grain_grain")
