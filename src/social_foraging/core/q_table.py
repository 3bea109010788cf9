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
(``scripts/bench/bench_scale.py``), the lookup is a small share of a decision, which scans every entity.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.typed import Dict, List

from social_foraging.core.actions import N_ACTIONS, N_ROLES

KERNELS = ("empty_table", "empty_visited", "empty_team", "row_or_fresh", "row_for_choice", "clone_table",
           "clone_team", "team_append", "table_size", "table_from_rows", "export_rows", "latest_eta")

ROLE_Q = 0                           # row[ROLE_Q:PATH_Q] = Q^(r)(s, role)
PATH_Q = ROLE_Q + N_ROLES            # row[PATH_Q:ETA] = Q^(p)(s, action)
ETA = PATH_Q + N_ACTIONS             # row[ETA:CHOSEN] = eta(s, action), -1 = never
CHOSEN = ETA + N_ACTIONS             # row[CHOSEN] = bit mask of the path actions this robot chose in s
ROW_WIDTH = CHOSEN + 1
NEVER = -1.0

ROW_TYPE = types.float64[::1]
TABLE_TYPE = types.DictType(types.int64, ROW_TYPE)


def fresh_row(q_floor: float) -> np.ndarray:
    """The row of a state never decided in: role Q 0 (Table I), path Q at the floor, eta never."""
    row = np.zeros(ROW_WIDTH)
    row[PATH_Q:ETA] = q_floor
    row[ETA:CHOSEN] = NEVER
    return row


# Every operation on the typed containers is a cached kernel: the same operation called from the
# interpreter would be compiled anew in every process (seconds of a robot node's start-up).

def empty_table():
    """An empty table (numba typed dict: state index -> row)."""
    return Dict.empty(key_type=types.int64, value_type=ROW_TYPE)


def empty_visited():
    """The team's visited states: state index -> bit mask of the path actions chosen there."""
    return Dict.empty(key_type=types.int64, value_type=types.int64)


def empty_team(m):
    """One empty table per robot, in a typed list (what the simulator kernel takes)."""
    tables = List.empty_list(TABLE_TYPE)
    for _ in range(m):
        tables.append(empty_table())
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


def clone_table(table):
    """A deep copy of one table (rows copied, not shared)."""
    out = empty_table()
    for s, row in table.items():
        out[s] = row.copy()
    return out


def clone_team(tables):
    """A deep copy of a typed list of tables."""
    out = List.empty_list(TABLE_TYPE)
    for table in tables:
        out.append(clone_table(table))
    return out


def team_append(tables, table):
    """Append a deep copy of ``table`` to the typed list ``tables``."""
    tables.append(clone_table(table))


def table_size(table):
    """Rows in a table."""
    return len(table)


def table_from_rows(states, rows):
    """A table from ``states`` (k,) and their ``rows`` (k, ROW_WIDTH)."""
    table = empty_table()
    for k in range(states.shape[0]):
        table[states[k]] = rows[k].copy()
    return table


def export_rows(table, states, rows):
    """Write a table's states and rows into ``states`` (k,) and ``rows`` (k, ROW_WIDTH), in dict order."""
    k = 0
    for s, row in table.items():
        states[k] = s
        rows[k] = row
        k += 1


def latest_eta(table):
    """The largest eta in a table (-1 when no action ever paid off)."""
    latest = NEVER
    for row in table.values():
        for a in range(ETA, CHOSEN):
            if row[a] > latest:
                latest = row[a]
    return latest
