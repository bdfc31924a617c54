"""How large is the uncertainty *as the M0-normalized law sees it*?

The neuro-agent law commands accelerations through the nominal model,
``τ = RNEA0(q, q̇, u)``, so what it must learn is the acceleration the true
plant adds on top of ``u``:

.. math:: h = \\mathrm{ABA}_{true}(q, \\dot q, \\mathrm{RNEA}_0(q, \\dot q, 0))

(zero commanded acceleration). :func:`acceleration_mismatch` evaluates it at
the arm's home pose moving at ``speed`` [rad/s] on every joint (the
``around-home`` path's top speed is 0.2 · π/2 ≈ 0.31 rad/s), for several
seeded plants. ``mrms scaling mismatch`` prints the per-joint worst case for
the recipes of :data:`RECIPES` (docs/high-dof.md, "Why the paper's numbers
do not carry over").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mrms import _validate as _v

__all__ = ["RECIPES", "acceleration_mismatch", "mismatch_table", "recipe"]

#: Uncertainty recipes compared by ``mrms scaling mismatch``.
RECIPES: tuple[str, ...] = ("paper", "first-probe", "high-dof")
#: Top speed of the default around-home path [rad/s].
PATH_SPEED = 0.2 * np.pi / 2


def recipe(name: str, arm: Any) -> list[dict[str, Any]]:
    """Uncertainty tables of recipe ``name`` for ``arm``.

    * ``paper``: the paper's Cases 1, 2, 4, every link scaled by 0.8;
    * ``first-probe``: ``random-inertial`` 0.1 (metric), a 0.5 kg payload and
      0.5 N·m·s/rad + 0.3 N·m friction (±30 %), the SI numbers of the first
      Panda probe in issue 5;
    * ``high-dof``: :func:`mrms.scenarios.high_dof.high_dof_uncertainty` with a
      payload of 2 % of the arm's mass.
    """
    from mrms.scenarios.high_dof import high_dof_uncertainty

    _v.choice(name, "recipe", RECIPES)
    if name == "paper":
        return [{"kind": "inertial-scaling", "factor": 0.8}]
    if name == "first-probe":
        return [{"kind": "random-inertial", "scale": 0.1},
                {"kind": "tip-payload", "mass": 0.5},
                {"kind": "joint-friction", "viscous": 0.5, "coulomb": 0.3, "spread": 0.3}]
    return list(high_dof_uncertainty(round(0.02 * arm.total_mass, 3)))     # "high-dof"


def acceleration_mismatch(arm: Any, uncertainty: Sequence[dict[str, Any]], *,
                          seeds: Sequence[int] = range(8),
                          speed: float = PATH_SPEED) -> NDArray[np.float64]:
    """``h`` [rad/s²] at home, all joints at ``speed``, one row per seed: ``(len(seeds), nv)``."""
    import pinocchio as pin

    from mrms.plant.plant import Plant
    from mrms.plant.uncertainty import uncertainty_from_dict

    models = [uncertainty_from_dict(u, key=f"uncertainty[{k}]")
              for k, u in enumerate(uncertainty)]
    q = arm.from_coordinates(arm.s_home)
    v = np.full(arm.nv, float(speed))
    tau = pin.rnea(arm.model, arm.model.createData(), q, v, np.zeros(arm.nv))
    out = np.zeros((len(seeds), arm.nv))
    for row, seed in enumerate(seeds):
        plant = Plant(arm, models, seed=seed)
        out[row] = plant.forward_dynamics(0.0, q, v, tau)
    return out


def mismatch_table(arms: Sequence[str], recipes: Sequence[str] = RECIPES,
                   seeds: Sequence[int] = range(8)) -> str:
    """Markdown: per arm and recipe, max over seeds of |h_k| per joint and overall."""
    from mrms.robots.loader import load_arm

    lines = ["| arm | recipe | max [rad/s²] | median joint [rad/s²] "
             "| per joint, max over seeds [rad/s²] (arms up to 8 joints) |",
             "|---|---|---|---|---|"]
    for name in arms:
        arm = load_arm(name)
        for rec in recipes:
            h = np.abs(acceleration_mismatch(arm, recipe(rec, arm), seeds=seeds)).max(axis=0)
            per = ", ".join(f"{x:.3g}" for x in h) if h.size <= 8 else "…"
            lines.append(f"| {name} | {rec} | {h.max():.3g} | {np.median(h):.3g} | {per} |")
    return "\n".join(lines) + "\n"
