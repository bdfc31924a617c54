"""Studies that run many experiments and write tables and plots.

:mod:`mrms.studies.scaling`: residual synchronization error and wall time versus
DOF (``chain-N``) and versus team size (random spanning trees and chains), as in
``mrms scaling dof`` / ``mrms scaling team`` (``docs/high-dof.md``).
:mod:`mrms.studies.mismatch`: the uncertainty as the M0-normalized law sees it,
accelerations ``h`` per joint (``mrms scaling mismatch``).
:mod:`mrms.studies.network`: synchronization against network delay, loss, dwell
time and trigger threshold (``mrms scaling delay|loss|dwell|trigger``,
``docs/network.md``); tables and plots in :mod:`mrms.studies.network_report`.
:mod:`mrms.studies.sync`: does a team of an arm synchronize with nothing but the arm
(issue 14's acceptance; ``tests/corpus/sync_table.py``, ``docs/tuning.md``).
:mod:`mrms.studies.tune`: the budgeted search of ``mrms tune``.
"""

from mrms.studies.mismatch import RECIPES, acceleration_mismatch, mismatch_table, recipe
from mrms.studies.report import markdown_table, plot_rows, read_csv, write_csv, write_outputs
from mrms.studies.scaling import (
    COLUMNS,
    DOFS,
    FULL,
    QUICK,
    TEAM_SIZES,
    TEAM_TOPOLOGIES,
    Case,
    StudySettings,
    controller_spec,
    dof_cases,
    run_case,
    run_cases,
    team_cases,
)
from mrms.studies.sync import REGISTRY_ARMS, sync_experiment, sync_row
from mrms.studies.tune import Candidate, TuneResult, tune

__all__ = [
    "COLUMNS",
    "DOFS",
    "FULL",
    "QUICK",
    "RECIPES",
    "REGISTRY_ARMS",
    "TEAM_SIZES",
    "TEAM_TOPOLOGIES",
    "Candidate",
    "Case",
    "StudySettings",
    "TuneResult",
    "acceleration_mismatch",
    "controller_spec",
    "dof_cases",
    "markdown_table",
    "mismatch_table",
    "plot_rows",
    "read_csv",
    "recipe",
    "run_case",
    "run_cases",
    "sync_experiment",
    "sync_row",
    "team_cases",
    "tune",
    "write_csv",
    "write_outputs",
]
