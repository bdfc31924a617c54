"""The experiment of a saved run: ``mrms config show DIR``, ``mrms run DIR``.

A run made from an experiment (the CLI, :func:`mrms.scenarios.run_experiment`)
stores it as ``metadata["experiment"]``; that is returned as it was. A run
made from Python (:func:`mrms.simulate` on a :class:`mrms.Team`) is written
back as an experiment from what its metadata records: the arms' sources
(``arm_sources``), topology, uncertainty, controller configuration,
trajectory, leader and initial settings, integrator and the team's seed.
What an experiment file cannot say (followers with different uncertainty
models, an uncertain leader, a hand-assembled team without a seed and with
random uncertainty) is refused with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mrms.errors import ConfigError, ResultFileError
from mrms.scenarios.experiment import Experiment

__all__ = ["experiment_from_result", "is_run_path"]

def is_run_path(target: str | Path) -> bool:
    """True for a run folder holding ``result.npz``, or a ``.npz`` result file."""
    p = Path(target)
    return (p.is_dir() and (p / "result.npz").is_file()) or (p.suffix == ".npz" and p.is_file())


def experiment_from_result(result: Any) -> Experiment:
    """The :class:`Experiment` that re-runs ``result`` (a Result or its folder).

    Raises:
        ResultFileError: The metadata lacks what an experiment needs (results of
            older versions without ``arm_sources`` and with file arms), or
            records a team an experiment file cannot describe.
    """
    from mrms.results.result import Result

    if not isinstance(result, Result):
        result = Result.load(result)
    md = result.metadata
    recorded = md.get("experiment")
    if isinstance(recorded, Mapping):
        try:
            return Experiment.from_dict(recorded)
        except ConfigError as exc:
            raise ResultFileError(f"the run's recorded experiment is not valid: {exc}") from exc
    return _rebuild(md, n_arms=int(result.q.shape[1]))


def _rebuild(md: Mapping[str, Any], n_arms: int) -> Experiment:
    def need(key: str) -> Any:
        if key not in md:
            raise ResultFileError(f"the result's metadata has no {key!r}, which an experiment "
                                  "file needs; it was written by an older mrms or by hand")
        return md[key]

    tables = _arm_tables(md, n_arms)
    followers = tables[1:]
    period = next(p for p in range(1, len(followers) + 1)
                  if all(followers[k] == followers[k % p] for k in range(len(followers))))
    arms = followers[:period]
    leader_arm: Any = "" if tables[0] == followers[0] else tables[0]

    plants = need("uncertainty")
    if not isinstance(plants, list) or not plants:
        raise ResultFileError("metadata 'uncertainty' must be a list with one entry per follower")
    if any(p != plants[0] for p in plants):
        raise ResultFileError(
            "the followers' plants have different uncertainty models, which an experiment "
            "file cannot describe (its 'uncertainty' list applies to every follower)")
    if md.get("leader_uncertainty"):
        raise ResultFileError("the leader's plant has uncertainty models "
                              f"{md['leader_uncertainty']}, which an experiment file cannot "
                              "describe (the leader's plant is nominal there)")
    uncertainty = list(plants[0])
    seed = md.get("team_seed", md.get("seed"))
    if seed is None:
        if uncertainty:  # random draws (random-inertial, friction spread, noise) need it
            raise ResultFileError("the team was assembled from ready plants, not by Team.build "
                                  "with a seed, so its uncertain plants cannot be drawn again")
        seed = 0
    controller = md.get("controller_config")
    if not isinstance(controller, Mapping):
        ctrl = need("controller")
        if not isinstance(ctrl, Mapping) or ctrl.get("name") == "neuro":
            raise ResultFileError("the result records no 'controller_config' (written by an "
                                  "older mrms), and the neuro controller's networks cannot be "
                                  "rebuilt from its summary")
        controller = ctrl
    sim = md.get("sim")
    if not isinstance(sim, Mapping):
        sim = {"duration": need("duration_s"), "dt": need("dt_s"),
               "integrator": need("integrator"), "record_every": need("record_every")}
    data = {
        "name": str(md.get("scenario") or "run"),
        "description": "written back from a saved run by `mrms config show DIR`",
        "arms": arms,
        "leader_arm": leader_arm,
        "topology": need("topology"),
        "uncertainty": uncertainty,
        "controller": dict(controller),
        "trajectory": need("trajectory"),
        "sim": dict(sim),
        "leader": dict(md.get("leader") or {}),
        "initial": dict(md.get("initial") or {}),
        "seed": int(seed),
    }
    try:
        return Experiment.from_dict(data)
    except ConfigError as exc:
        raise ResultFileError(f"cannot write this run as an experiment: {exc}") from exc


def _arm_tables(md: Mapping[str, Any], n_arms: int) -> list[Any]:
    from mrms.robots.origin import ArmOrigin
    from mrms.robots.registry import ARM_SPECS

    sources = md.get("arm_sources")
    names = md.get("arms")
    out: list[Any] = []
    for k in range(n_arms):
        src = sources[k] if isinstance(sources, list) and k < len(sources) else None
        if src is not None:
            try:
                out.append(ArmOrigin.from_dict(src).arm_table())
            except ResultFileError as exc:
                raise ResultFileError(f"metadata 'arm_sources'[{k}]: {exc}") from None
            continue
        name = names[k] if isinstance(names, list) and k < len(names) else None
        if isinstance(name, str) and (name in ARM_SPECS or name.startswith("chain-")):
            out.append(name)
            continue
        role = "leader" if k == 0 else f"follower {k}"
        raise ResultFileError(
            f"the result does not record where the {role}'s arm {name!r} came from (no "
            "'arm_sources'; written by an older mrms or with arms not made by mrms.load_arm), "
            "so no experiment file can load it")
    return out
