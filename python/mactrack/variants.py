"""The named controller variants that reports compare, as changes to a configuration.

- ``mac``: the configuration as given (by default the point output, the tracking form of
  eq. 21, the crab-consistent reference and the online skid estimate).
- ``mac-point``: the same told ``eta(k)`` at every step (seed eq. 28), as the seed's
  simulations are.
- ``mac-pose-literal``: the seed's formulation as written: the full pose as output (Theorem 1
  uses ``X_m``) solved in the least-squares sense, eq. 21 in its set-point form, ``x_m``
  simulated online (eq. 12, 20), ``eta(k)`` told and held (eq. 27-28), no crab angle, and
  ``epsilon = 0.5`` (the seed names no value; docs/scenarios.md's minimal configuration does).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mactrack.config import Config
from mactrack.errors import ConfigError

#: Label -> changes to ``[controller]``.
VARIANTS: Mapping[str, Mapping[str, Any]] = {
    "mac": {},
    "mac-point": {"output": "point", "skid": "known"},
    "mac-pose-literal": {
        "output": "pose",
        "reference": "setpoint",
        "prediction": "open-loop",
        "crab": False,
        "skid": "known",
        "skid_rate": "hold",
        "epsilon": 0.5,
    },
}


def variant_config(config: Config, label: str) -> Config:
    """``config`` with the controller of variant ``label``."""
    if label not in VARIANTS:
        raise ConfigError(f"controller variant {label!r}: expected one of {', '.join(VARIANTS)}")
    return config.with_changes({"controller": VARIANTS[label]})
