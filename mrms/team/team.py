"""A team: one leader arm, n follower arms, their plants and a topology.

The team is the unit the simulator integrates. Its state is held as arrays
over followers × joints (see ``docs/conventions.md``); this module only
checks that the pieces fit together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrms.errors import DimensionError
from mrms.plant.plant import Plant
from mrms.plant.uncertainty import Uncertainty
from mrms.robots.arm import Arm
from mrms.team.topology import Topology

__all__ = ["Team"]


def _layout(arm: Arm) -> tuple[tuple[str, int, int], ...]:
    return tuple((j.kind, j.idx_q, j.idx_v) for j in arm.joints)


@dataclass(frozen=True, eq=False)
class Team:
    """Leader + followers + communication topology.

    Attributes:
        leader: The leader's arm (nominal model).
        leader_plant: The leader's true plant.
        followers: Follower arms, follower ``i`` (1-based in the paper) at
            index ``i - 1``. Arms may differ but must share the joint layout
            (same nq, nv and joint kinds) so that their errors compare.
        plants: The followers' true plants, same order.
        topology: Who hears whom; ``topology.n_followers == len(followers)``.
        seed: The root seed :meth:`build` drew the plants with (``None`` when
            the team was assembled from ready plants).
    """

    leader: Arm
    leader_plant: Plant
    followers: tuple[Arm, ...]
    plants: tuple[Plant, ...]
    topology: Topology
    seed: int | None = None

    def __post_init__(self) -> None:
        n = self.topology.n_followers
        if len(self.followers) != n or len(self.plants) != n:
            raise DimensionError(
                f"the topology has {n} followers but the team has {len(self.followers)} follower "
                f"arms and {len(self.plants)} plants"
            )
        ref = _layout(self.leader)
        for i, arm in enumerate(self.followers, start=1):
            if arm.nv != self.leader.nv or arm.nq != self.leader.nq:
                raise DimensionError(
                    f"follower {i} ({arm.name}) has nq={arm.nq}, nv={arm.nv} but the leader "
                    f"({self.leader.name}) has nq={self.leader.nq}, nv={self.leader.nv}; every arm "
                    "of a team needs the same number of joints"
                )
            if _layout(arm) != ref:
                raise DimensionError(
                    f"follower {i} ({arm.name}) has joint kinds {[j.kind for j in arm.joints]} but "
                    f"the leader has {[j.kind for j in self.leader.joints]}; synchronization "
                    "compares joint by joint, so the joint kinds must match"
                )
        for i, (arm, plant) in enumerate(zip(self.followers, self.plants, strict=True), start=1):
            if plant.arm is not arm:
                raise DimensionError(f"plant {i} was not built from follower arm {i}")

    @classmethod
    def build(
        cls,
        arm: Arm | Sequence[Arm],
        topology: Topology,
        *,
        uncertainty: Sequence[Uncertainty] = (),
        leader: Arm | None = None,
        leader_uncertainty: Sequence[Uncertainty] = (),
        seed: int = 0,
    ) -> Team:
        """Build a team whose followers share (or cycle through) the given arms.

        Args:
            arm: The follower arm, or a list cycled over the followers
                (a heterogeneous team).
            topology: The communication graph (fixes the number of followers).
            uncertainty: Uncertainty models of every follower plant; random
                ones draw different values per follower.
            leader: The leader arm (default: the first follower arm).
            leader_uncertainty: Uncertainty of the leader's plant (default none).
            seed: Root seed; follower ``i``'s plant gets the ``i``-th child of
                ``numpy.random.SeedSequence(seed)``, the leader child 0.
        """
        arms = [arm] if isinstance(arm, Arm) else list(arm)
        if not arms:
            raise DimensionError("a team needs at least one follower arm")
        n = topology.n_followers
        followers = tuple(arms[k % len(arms)] for k in range(n))
        leader = leader if leader is not None else followers[0]
        seeds = np.random.SeedSequence(seed).spawn(n + 1)
        plants = tuple(Plant(a, uncertainty, seed=s)
                       for a, s in zip(followers, seeds[1:], strict=True))
        return cls(
            leader=leader,
            leader_plant=Plant(leader, leader_uncertainty, seed=seeds[0]),
            followers=followers,
            plants=plants,
            topology=topology,
            seed=int(seed) if isinstance(seed, (int, np.integer)) else None,
        )

    @property
    def n_followers(self) -> int:
        """Number of followers n."""
        return self.topology.n_followers

    @property
    def nq(self) -> int:
        """Configuration size of every arm."""
        return self.leader.nq

    @property
    def nv(self) -> int:
        """Joints per arm m."""
        return self.leader.nv

    @property
    def homogeneous(self) -> bool:
        """True when every follower is the same :class:`Arm` object."""
        return all(a is self.followers[0] for a in self.followers)
