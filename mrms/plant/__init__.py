"""True plants: nominal arm + composable uncertainty models."""

from mrms.plant.plant import Plant
from mrms.plant.uncertainty import (
    Disturbance,
    InertialScaling,
    JointFriction,
    RandomInertial,
    TipPayload,
    Uncertainty,
    uncertainty_from_dict,
)

__all__ = [
    "Disturbance",
    "InertialScaling",
    "JointFriction",
    "Plant",
    "RandomInertial",
    "TipPayload",
    "Uncertainty",
    "uncertainty_from_dict",
]
