"""ctypes binding of tribodem_physics.so: the patch-model physics of the plugin without LAMMPS.

The same C++ code as fix tribo/patch (tribo_patch_geometry.h, tribo_transfer.h, tribo_coulomb.h),
for unit tests and for the analysis, which regenerates each grain's patches from the seed and
the grain's patch key (an output column of the fix) instead of storing them
(docs/fix_tribo_patch.md). `output_columns()` is the fix's per-atom column layout, read from the
C++ definition (tribo_outputs.h), the only place it is written down.
"""

from __future__ import annotations

import ctypes
import enum
import functools
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import plugin_dir

PHYSICS_FILE = "tribodem_physics.so"
DBL_P = ctypes.POINTER(ctypes.c_double)
INT_P = ctypes.POINTER(ctypes.c_int)


@functools.lru_cache(maxsize=1)
def physics() -> ctypes.CDLL:
    """The physics library beside the plugin, with typed signatures."""
    lib = ctypes.CDLL(str(Path(plugin_dir()) / PHYSICS_FILE))
    sig = {
        "tribodem_condenser_area": (ctypes.c_double, [ctypes.c_double] * 3),
        "tribodem_condenser_transfer": (ctypes.c_double, [ctypes.c_double] * 8),
        "tribodem_condenser_wall_saturation": (ctypes.c_double, [ctypes.c_double] * 3),
        "tribodem_trapped_reservoir": (ctypes.c_longlong, [ctypes.c_double] * 2),
        "tribodem_trapped_onset": (None, [ctypes.c_longlong, ctypes.c_longlong, INT_P, INT_P]),
        "tribodem_generate_patches": (ctypes.c_int, [ctypes.c_int64, ctypes.c_int64, ctypes.c_int, ctypes.c_int,
                                                     ctypes.c_double, ctypes.c_double, ctypes.c_int, DBL_P, INT_P]),
        "tribodem_output_columns": (None, [INT_P]),
        "tribodem_contact_attempt": (ctypes.c_int, [ctypes.c_int, ctypes.c_int] + [ctypes.c_longlong] * 4
                                     + [ctypes.c_int] * 5 + [INT_P]),
        "tribodem_lattice_cell_key": (ctypes.c_longlong, [DBL_P, ctypes.c_double]),
        "tribodem_wall_patch_donor": (ctypes.c_int, [ctypes.c_longlong, ctypes.c_longlong, ctypes.c_double]),
        "tribodem_cylinder_touching": (ctypes.c_int, [ctypes.c_int, DBL_P] + [ctypes.c_double] * 3
                                       + [ctypes.c_int] * 2 + [ctypes.c_double] * 2 + [DBL_P, ctypes.c_double,
                                                                                       INT_P, DBL_P,
                                                                                       ctypes.POINTER(ctypes.c_longlong)]),
        "tribodem_parse_coulomb": (ctypes.c_int, [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int,
                                                  DBL_P, ctypes.c_char_p, ctypes.c_int]),
        "tribodem_ideal_angular_spacing": (ctypes.c_double, [ctypes.c_int, ctypes.c_int]),
        "tribodem_nearest_patch": (ctypes.c_int, [DBL_P, ctypes.c_int, DBL_P]),
        "tribodem_quat_rotate": (None, [DBL_P, DBL_P, DBL_P]),
        "tribodem_quat_integrate": (None, [DBL_P, DBL_P, ctypes.c_double, ctypes.c_int]),
        "tribodem_transfer_direction": (ctypes.c_int, [ctypes.c_int] * 5),
        "tribodem_attempt_due": (ctypes.c_int, [ctypes.c_int] * 3),
        "tribodem_open_sides": (ctypes.c_int, [INT_P, INT_P, ctypes.c_int, ctypes.c_int]),
        "tribodem_can_transfer": (ctypes.c_int, [ctypes.c_int] * 2),
        "tribodem_contact_candidates": (ctypes.c_int, [DBL_P, DBL_P, ctypes.c_int, ctypes.c_int, ctypes.c_double,
                                                       INT_P, ctypes.POINTER(ctypes.c_longlong), INT_P,
                                                       ctypes.c_int]),
        "tribodem_patch_list": (ctypes.c_int, [DBL_P, DBL_P, DBL_P, INT_P, ctypes.c_int, DBL_P, DBL_P,
                                               ctypes.c_double, ctypes.c_double, ctypes.c_int, INT_P, ctypes.c_int]),
        "tribodem_patch_force": (ctypes.c_int, [ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                                DBL_P, DBL_P, ctypes.c_double, ctypes.c_double, DBL_P, DBL_P]),
        "tribodem_patch_force_soft": (ctypes.c_int, [ctypes.c_int] + [ctypes.c_double] * 4
                                      + [DBL_P, DBL_P, ctypes.c_double, ctypes.c_double, DBL_P, DBL_P]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    return lib


def dptr(a: np.ndarray):
    return a.ctypes.data_as(DBL_P)


def generate(seed: int, tag: int, n: int, dim: int = 3, d0_factor: float = 0.5, p: float = 0.5,
             max_tries: int = 1000):
    """(status, generators (n,3), donor flags (n,)) exactly as fix tribo/patch makes them."""
    lib = physics()
    gen = np.zeros((n, 3))
    donor = np.zeros(n, dtype=np.intc)
    angle = d0_factor * lib.tribodem_ideal_angular_spacing(n, dim)
    status = lib.tribodem_generate_patches(seed, tag, n, dim, angle, p, max_tries, dptr(gen),
                                           donor.ctypes.data_as(INT_P))
    return status, gen, donor


class OutputColumns(NamedTuple):
    """0-based columns of fix tribo/patch's per-atom array (LAMMPS' f_ID[k] is column k - 1)."""

    net_charge: int
    quat: slice          # w, x, y, z
    npatch: int
    patch_key: int
    patch0: int          # charge of patch k in column patch0 + k


@functools.lru_cache(maxsize=1)
def output_columns() -> OutputColumns:
    cols = np.zeros(5, dtype=np.intc)
    physics().tribodem_output_columns(cols.ctypes.data_as(INT_P))
    q, quat, npatch, key, patch0 = (int(c) for c in cols)
    return OutputColumns(q, slice(quat, quat + 4), npatch, key, patch0)


class CoulombLaw(enum.IntEnum):
    """The patch Coulomb laws, the `style` of the C API; the values and their `cutoff` words are
    those of TRIBODEM_COULOMB_LAWS (tribo_coulomb.h), the one C++ table of laws (checked by the tests)."""
    HARD = 0
    SHIFTED = 1
    SCREENED = 2


def parse_coulomb(words: list[str]) -> tuple[int, dict, str]:
    """Parse the Coulomb keyword at words[0] as pair coul/patch and fix tribo/wall do: (words
    used, settings, error text); used 0: not a Coulomb keyword, -1: refused."""
    arr = (ctypes.c_char_p * len(words))(*(w.encode() for w in words))
    out = np.zeros(6)
    message = ctypes.create_string_buffer(512)
    used = physics().tribodem_parse_coulomb(len(words), arr, 0, dptr(out), message, len(message))
    names = ("law", "lambda", "rcut", "rcut_factor", "soften", "soften_factor")
    return used, dict(zip(names, out.tolist())), message.value.decode()


def contact_attempt(rule: int, remembered: tuple[int, int] | None, now: tuple[int, int], side_a: tuple[int, int],
                    side_b: tuple[int, int], cap: int) -> tuple[bool, int]:
    """The contact rule of both contact types (tribo_contact_model.h): (attempt due, direction);
    remembered None: a new contact; sides are (donor flag, count)."""
    direction = ctypes.c_int(0)
    mem = remembered or (0, 0)
    due = physics().tribodem_contact_attempt(rule, remembered is not None, mem[0], mem[1], now[0], now[1],
                                             side_a[0], side_a[1], side_b[0], side_b[1], cap,
                                             ctypes.byref(direction))
    return bool(due), direction.value


def condenser_area(ri: float, rj: float, overlap: float) -> float:
    """Contact area pi R* delta of the condenser model (rj <= 0: a wall, R* = ri)."""
    return physics().tribodem_condenser_area(ri, rj, overlap)


def condenser_transfer(ds: float, z0: float, ke: float, dphi: float, qi: float, ri: float, qj: float = 0.0,
                       rj: float = 0.0) -> float:
    """Charge moved to body i while the contact area grows by ds (tribo_condenser.h; rj <= 0: a wall)."""
    return physics().tribodem_condenser_transfer(ds, z0, ke, dphi, qi, ri, qj, rj)


def condenser_wall_saturation(r: float, dphi: float, ke: float) -> float:
    """The charge a sphere tends to against a grounded wall, q = R dphi / k_e (dphi in volts)."""
    return physics().tribodem_condenser_wall_saturation(r, dphi, ke)


def trapped_reservoir(rho_h: float, r: float) -> int:
    """High-energy electrons of a grain: round(rho_H 4 pi R^2) (tribo_trapped.h)."""
    return int(physics().tribodem_trapped_reservoir(rho_h, r))


def trapped_onset(nh_a: int, nh_b: int) -> tuple[int, int]:
    """Packets given by each grain at a contact onset (tribo_trapped.h)."""
    a, b = ctypes.c_int(0), ctypes.c_int(0)
    physics().tribodem_trapped_onset(nh_a, nh_b, ctypes.byref(a), ctypes.byref(b))
    return a.value, b.value
