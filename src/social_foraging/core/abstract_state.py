"""The abstract state of eq. 6, s = {g, c, n(P2), n(S_P1), mu}, and its dense table index.

``g`` single entities and ``c`` clusters on the field, ``n(P2)`` / ``n(S_P1)`` robots of each type
still active (executing or choosing an action), ``mu`` = 1 when a higher-ranked robot is active and
competing for the entities on the field (heading to one). The index is mixed-radix over
g in 0..n, c in 0..n//2, n(P2) in 0..m(P2), n(S_P1) in 0..m(S_P1), mu in {0, 1}, so a learner's
table has ``StateEncoding.size`` rows; that size never exceeds the eq. 6 bound
2 (m+1)^2 [(n+1)^2/4 + n + 1] (``complexity_bounds.abstract_state_bound``).
"""

from __future__ import annotations

from dataclasses import dataclass

from social_foraging.core.scenario import Scenario


@dataclass(frozen=True)
class StateEncoding:
    """Sizes of the eq. 6 state variables, fixed by the scenario."""

    n_entities: int
    n_p2: int
    n_s_p1: int

    @property
    def cluster_levels(self) -> int:
        """Number of possible cluster counts, 0..n//2."""
        return self.n_entities // 2 + 1

    @property
    def size(self) -> int:
        """Rows of a dense table indexed by ``index``."""
        return (self.n_entities + 1) * self.cluster_levels * (self.n_p2 + 1) * (self.n_s_p1 + 1) * 2

    def index(self, singles: int, clusters: int, active_p2: int, active_s_p1: int, mu: bool) -> int:
        """Dense index of s = {g, c, n(P2), n(S_P1), mu}; ValueError outside the encoding."""
        if not (0 <= singles <= self.n_entities and 0 <= clusters < self.cluster_levels
                and singles + 2 * clusters <= self.n_entities
                and 0 <= active_p2 <= self.n_p2 and 0 <= active_s_p1 <= self.n_s_p1):
            raise ValueError(f"state (g={singles}, c={clusters}, n_p2={active_p2}, n_s_p1={active_s_p1}) "
                             f"is outside the encoding {self.describe()}")
        return encode_state(singles, clusters, active_p2, active_s_p1, int(bool(mu)),
                            self.cluster_levels, self.n_p2 + 1, self.n_s_p1 + 1)

    def decode(self, index: int) -> tuple[int, int, int, int, bool]:
        """Inverse of ``index``: (g, c, n_p2, n_s_p1, mu)."""
        if not 0 <= index < self.size:
            raise ValueError(f"state index {index} outside 0..{self.size - 1}")
        mu = index % 2
        index //= 2
        s_p1 = index % (self.n_s_p1 + 1)
        index //= self.n_s_p1 + 1
        p2 = index % (self.n_p2 + 1)
        index //= self.n_p2 + 1
        clusters = index % self.cluster_levels
        singles = index // self.cluster_levels
        return singles, clusters, p2, s_p1, bool(mu)

    def describe(self) -> str:
        """Text stored in policy files so a table is only loaded with the encoding it was learned in."""
        return (f"eq6 mixed-radix index ((((g*{self.cluster_levels}+c)*{self.n_p2 + 1}+n_p2)*"
                f"{self.n_s_p1 + 1}+n_s_p1)*2+mu); g<= {self.n_entities}")


def encode_state(singles: int, clusters: int, active_p2: int, active_s_p1: int, mu: int,
                 cluster_levels: int, p2_levels: int, s_p1_levels: int) -> int:
    """Mixed-radix index used by the simulator kernel and by ``StateEncoding.index``."""
    return (((singles * cluster_levels + clusters) * p2_levels + active_p2) * s_p1_levels + active_s_p1) * 2 + mu


def state_encoding(scenario: Scenario) -> StateEncoding:
    """The encoding sized from a scenario's entity count and team composition."""
    return StateEncoding(scenario.entities.count, scenario.count_of_type("P2"), scenario.count_of_type("S_P1"))


def build_abstract_state(encoding: StateEncoding, singles: int, clusters: int, active_p2: int,
                         active_s_p1: int, higher_rank_competing: bool) -> int:
    """Table index of the eq. 6 state a robot observes.

    ``singles`` / ``clusters``: entities counted on the field; ``active_p2`` / ``active_s_p1``: robots
    of each type still active (the observer included); ``higher_rank_competing``: mu, always False
    in the non-social condition.
    """
    return encoding.index(singles, clusters, active_p2, active_s_p1, higher_rank_competing)
