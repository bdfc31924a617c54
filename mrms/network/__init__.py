"""The network layer: delays, losses, switching and failing links, event-triggered messages.

Between the team's states and the synchronization law sits one channel per
directed edge of the topology (leader → follower edges included). A run with a
:class:`NetworkConfig` (``Simulator(..., network=...)``, the ``[network]`` table of
an experiment) gives the law only what arrives; ``docs/network.md`` defines the
models and what each term of the law reads.

* :mod:`mrms.network.config`: the configuration (frozen, validated dataclasses).
* :mod:`mrms.network.models`: delay and loss models (families by ``kind``).
* :mod:`mrms.network.processes`: the state-independent processes of one run.
* :mod:`mrms.network.runtime`: what every receiver holds, evaluation by evaluation.
* :mod:`mrms.network.graphs`: edge checks and joint connectivity.
* :mod:`mrms.network.theory`: what the linear theory predicts (trigger bounds, delays).
* what a run records of it: :mod:`mrms.results.network` (keys, summary) and
  :mod:`mrms.sim._netrecord` (the recorder, the statistics).
"""

from mrms.network.config import (
    ON_DOWN,
    ORDERS,
    EdgeChannel,
    Failure,
    NetworkConfig,
    Schedule,
    Trigger,
)
from mrms.network.models import (
    BernoulliLoss,
    ConstantDelay,
    Delay,
    GilbertElliottLoss,
    Loss,
    NoLoss,
    SinusoidDelay,
    UniformDelay,
    delay_kinds,
    loss_kinds,
)

__all__ = [
    "ON_DOWN",
    "ORDERS",
    "BernoulliLoss",
    "ConstantDelay",
    "Delay",
    "EdgeChannel",
    "Failure",
    "GilbertElliottLoss",
    "Loss",
    "NetworkConfig",
    "NoLoss",
    "Schedule",
    "SinusoidDelay",
    "Trigger",
    "UniformDelay",
    "delay_kinds",
    "loss_kinds",
]
