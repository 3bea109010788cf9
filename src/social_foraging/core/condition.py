"""Which social components a learner uses: the social condition, the paper's non-social baseline, and ablations.

Kept apart from the trainer so that a command line can offer the conditions without importing numba.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

COMPONENTS = ("role_preference", "filtering", "leader_reward", "optimistic_update", "temporal_tiebreak",
              "mu_in_state")


@dataclass(frozen=True)
class Condition:
    """Which social components are on. ``social`` also enables the leader path actions.

    Non-social = all off (standard Q-learning at both levels, random tie-break, mu = 0, no
    filtering, no leader action or reward); social = all on; an ablation switches one off.
    """

    social: bool
    role_preference: bool
    filtering: bool
    leader_reward: bool
    optimistic_update: bool
    temporal_tiebreak: bool
    mu_in_state: bool

    @classmethod
    def social_default(cls) -> "Condition":
        """Every social component on."""
        return cls(True, True, True, True, True, True, True)

    @classmethod
    def non_social(cls) -> "Condition":
        """The paper's baseline: no social knowledge."""
        return cls(False, False, False, False, False, False, False)

    @classmethod
    def without(cls, component_name: str) -> "Condition":
        """The social condition with one component (a name in ``COMPONENTS``) switched off."""
        if component_name not in COMPONENTS:
            raise ValueError(f"unknown component '{component_name}' (known: {', '.join(COMPONENTS)})")
        return replace(cls.social_default(), **{component_name: False})

    @property
    def label(self) -> str:
        """Short name: 'social', 'non_social' or 'social_without_<component>'."""
        if self == Condition.social_default():
            return "social"
        if self == Condition.non_social():
            return "non_social"
        off = [c for c in COMPONENTS if not getattr(self, c)]
        return "social_without_" + "_and_".join(off) if self.social else "custom_" + "_".join(
            c for c in COMPONENTS if getattr(self, c))

    def as_dict(self) -> dict[str, bool]:
        """Field name -> value (for reports and policy files)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


# The two conditions by the names that commands, parameter files and environments use.
CONDITIONS = {"social": Condition.social_default, "non_social": Condition.non_social}
