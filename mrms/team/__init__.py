"""Teams: leader and followers over a directed communication topology."""

from mrms.team.team import Team
from mrms.team.topology import PRESETS, Topology, unreachable_followers

__all__ = ["PRESETS", "Team", "Topology", "unreachable_followers"]
