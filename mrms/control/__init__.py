"""Synchronization laws: the neuro-agent law of the paper and its baselines.

Every law is a :class:`Controller` registered under its :attr:`Controller.name`
(``controller.name`` in an experiment, ``--set controller=NAME``); this module
imports every built-in law so the registry is complete (:func:`controller_names`).

* ``neuro``: :class:`NeuroSyncController` (:class:`NeuroSyncConfig`), eqs. (29)-(45);
* ``pd``: :class:`PDController`, ``oracle``: :class:`OracleController`
  (:class:`ConsensusConfig`);
* ``conventional``: :class:`ConventionalController` (:class:`ConventionalConfig`).
"""

from mrms.control.base import (
    Controller,
    TeamState,
    controller_class,
    controller_from_dict,
    controller_names,
)
from mrms.control.baselines import (
    ConsensusConfig,
    ConventionalConfig,
    ConventionalController,
    OracleController,
    PDController,
)
from mrms.control.neuro import NeuroSyncConfig, NeuroSyncController
from mrms.control.rbf import RBFNetwork, RBFSpec

__all__ = [
    "ConsensusConfig",
    "Controller",
    "ConventionalConfig",
    "ConventionalController",
    "NeuroSyncConfig",
    "NeuroSyncController",
    "OracleController",
    "PDController",
    "RBFNetwork",
    "RBFSpec",
    "TeamState",
    "controller_class",
    "controller_from_dict",
    "controller_names",
]
