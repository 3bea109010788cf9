"""One robot's learned tables, stored sparsely: a row per eq. 6 state the robot has decided in.

A row holds everything Table I keeps per state: the role values Q^(r)(s, .) (``N_ROLES``), the path
values Q^(p)(s, .) and the eq. 8 trial indices eta(s, .) (``N_ACTIONS`` each), and the bit mask of
the path actions the robot chose in s (its visited state-action pairs). A state that has
no row reads as the fresh row (role Q = 0, path Q = the floor, eta = -1), exactly what a dense
table initialised that way would hold there, so learning on a sparse table gives the dense
table's results draw for draw while its memory grows with the states visited, never with the
eq. 6 bound.

The table is a numba typed dict from the eq. 6 mixed-radix index (``abstract_state.encode_state``)
to a float64 row. eta is stored as float64 in the row (trial indices are exact below 2^53), so
one lookup serves both levels. Measured against open addressing and a state -> row-index dict
(``scripts/bench_scale.py``), the lookup is a small share of a decision, which scans every entity.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.typed import Dict, List

from social_foraging.core.actions import N_ACTIONS, N_ROLES

KERNELS = ("row_or_fresh", "row_for_choice", "copy_table")

ROLE_Q = 0                           # row[ROLE_Q:PATH_Q] = Q^(r)(s, role)
PATH_Q = ROLE_Q + N_ROLES            # row[PATH_Q:ETA] = Q^(p)(s, action)
ETA = PATH_Q + N_ACTIONS             # row[ETA:CHOSEN] = eta(s, action), -1 = never
CHOSEN = ETA + N_ACTIONS             # row[CHOSEN] = bit mask of the path actions this robot chose in s
ROW_WIDTH = CHOSEN + 1
NEVER = -1.0

ROW_TYPE = types.float64[::1]


def fresh_row(q_floor: float) -> np.ndarray:
    """The row of a state never decided in: role Q 0 (Table I), path Q at the floor, eta never."""
    row = np.zeros(ROW_WIDTH)
    row[PATH_Q:ETA] = q_floor
    row[ETA:CHOSEN] = NEVER
    return row


def new_table():
    """An empty table (numba typed dict: state index -> row)."""
    return Dict.empty(key_type=types.int64, value_type=ROW_TYPE)


def visited_set():
    """The team's visited states: state index -> bit mask of the path actions chosen there."""
    return Dict.empty(key_type=types.int64, value_type=types.int64)


def new_team_tables(m: int):
    """One empty table per robot, in a numba typed list (what the simulator kernel takes)."""
    tables = List.empty_list(types.DictType(types.int64, ROW_TYPE))
    for _ in range(m):
        tables.append(new_table())
    return tables


def row_or_fresh(table, s, fresh):
    """The row of state ``s``, or ``fresh`` (not inserted) when the robot never decided in s.

    Used to read a bootstrap target: reading must not make the table grow.
    """
    if s in table:
        return table[s]
    return fresh


def row_for_choice(table, s, fresh):
    """The row of state ``s``, inserting a copy of ``fresh`` the first time the robot decides in s."""
    if s in table:
        return table[s]
    row = fresh.copy()
    table[s] = row
    return row


def copy_table(table, out):
    """Copy every row of ``table`` into the empty table ``out`` (rows are copied, not shared)."""
    for s, row in table.items():
        out[s] = row.copy()


class QTable:
    """One robot's sparse table with its fresh row: what the robot agent's learners share.

    ``role_q`` / ``path_q`` / ``eta`` return views into the state's row (or into the fresh row, which
    must then only be read, unless ``insert``).
    """

    def __init__(self, q_floor: float, table=None) -> None:
        self.fresh = fresh_row(q_floor)
        self.table = new_table() if table is None else table

    def __len__(self) -> int:
        return len(self.table)

    def row(self, s: int, insert: bool = False) -> np.ndarray:
        """The row of state ``s``; the fresh row (read only) when absent, unless ``insert``."""
        from social_foraging.core import kernels
        k = kernels.fast()
        return (k.row_for_choice if insert else k.row_or_fresh)(self.table, int(s), self.fresh)

    def role_q(self, s: int, insert: bool = False) -> np.ndarray:
        """Q^(r)(s, .)."""
        return self.row(s, insert)[ROLE_Q:PATH_Q]

    def path_q(self, s: int, insert: bool = False) -> np.ndarray:
        """Q^(p)(s, .)."""
        return self.row(s, insert)[PATH_Q:ETA]

    def eta(self, s: int, insert: bool = False) -> np.ndarray:
        """eta(s, .) (float64; -1 = never)."""
        return self.row(s, insert)[ETA:CHOSEN]

    def mark_chosen(self, s: int, a: int) -> None:
        """Record that the robot chose path action ``a`` in ``s`` (its visited state-action pairs)."""
        row = self.row(s, insert=True)
        row[CHOSEN] = int(row[CHOSEN]) | (1 << int(a))


def table_from_arrays(states: np.ndarray, rows: np.ndarray):
    """A table from ``states`` (k,) and their ``rows`` (k, ROW_WIDTH)."""
    table = new_table()
    for s, row in zip(np.asarray(states, dtype=np.int64).tolist(), np.asarray(rows, dtype=float)):
        table[s] = np.ascontiguousarray(row)
    return table


def table_arrays(table) -> tuple[np.ndarray, np.ndarray]:
    """(states (k,), rows (k, ROW_WIDTH)) of a table, states ascending (a canonical order for files)."""
    states = np.array(sorted(table.keys()), dtype=np.int64)
    rows = np.empty((len(states), ROW_WIDTH))
    for k, s in enumerate(states.tolist()):
        rows[k] = table[s]
    return states, rows


def tables_equal(a, b) -> bool:
    """Whether two sequences of tables hold the same states with the same rows, robot by robot."""
    a, b = list(a), list(b)
    if len(a) != len(b):
        return False
    for table_a, table_b in zip(a, b):
        (states_a, rows_a), (states_b, rows_b) = table_arrays(table_a), table_arrays(table_b)
        if not (np.array_equal(states_a, states_b) and np.array_equal(rows_a, rows_b)):
            return False
    return True


def clone_table(table):
    """A deep copy of one table."""
    from social_foraging.core import kernels
    out = new_table()
    if len(table):
        kernels.fast().copy_table(table, out)
    return out


def clone_team_tables(tables):
    """Deep copies of tables (any iterable of them), in a typed list for the simulator kernel."""
    out = List.empty_list(types.DictType(types.int64, ROW_TYPE))
    for table in tables:
        out.append(clone_table(table))
    return out
