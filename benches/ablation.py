"""The README's table "Where the seed's formulation falls short": the seed-literal controller
and the changes that lead to the default, one at a time, eta told in every row, on fig8-noslip
and fig8-skid (rms / max of the settled position error of H).

    python benches/ablation.py
"""

from __future__ import annotations

from typing import Any

from mactrack import scenario_config, simulate
from mactrack.variants import variant_config

LITERAL = {
    "output": "pose",
    "reference": "setpoint",
    "prediction": "open-loop",
    "crab": False,
    "skid": "known",
    "skid_rate": "hold",
}
POINT = {**LITERAL, "output": "point", "prediction": "measured"}
#: The default controller told eta: the point output, the tracking form, the crab angle and eta
#: extrapolated, on the scenario's own configuration, so epsilon takes its default (0.68 on a
#: floor of unknown friction) instead of the seed-literal variant's 0.5.
DEFAULT_TOLD = {
    **POINT,
    "reference": "tracking",
    "crab": True,
    "skid_rate": "extrapolate",
}
#: Rows changed from the scenario's configuration instead of the seed-literal variant's.
FROM_DEFAULT = {"**+ `epsilon` at its default, 0.68 (the default told)**", "+ lateral correction"}

#: (row label, changes to [controller] from the seed-literal variant, or from the scenario's
#: configuration for the rows of FROM_DEFAULT)
ROWS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("seed-literal: pose, set-point form, open-loop `x_m`, eta held, no crab", {}),
    ("+ tracking form of eq. 21", {"reference": "tracking"}),
    ("+ `x_m` from the measured pose", {"reference": "tracking", "prediction": "measured"}),
    (
        "+ crab-consistent reference heading",
        {"reference": "tracking", "prediction": "measured", "crab": True},
    ),
    ("point C output, set-point form, no crab, eta held", POINT),
    ("point C output, tracking form, no crab, eta held", {**POINT, "reference": "tracking"}),
    (
        "point C output, tracking form, crab, eta held",
        {**POINT, "reference": "tracking", "crab": True},
    ),
    (
        "point C output, tracking form, crab, eta extrapolated",
        {**POINT, "reference": "tracking", "crab": True, "skid_rate": "extrapolate"},
    ),
    ("**+ `epsilon` at its default, 0.68 (the default told)**", DEFAULT_TOLD),
    (
        "+ lateral correction of H, `lateral_time_constant = 1.5 T` (as the default estimating)",
        {**DEFAULT_TOLD, "lateral_time_constant": 0.15},
    ),
)


def _mm(metres: float) -> str:
    millimetres = metres * 1e3
    return f"{millimetres:.0f}" if millimetres >= 100 else f"{millimetres:#.3g}"


def main() -> None:
    print("| controller | fig8-noslip rms / max [mm] | fig8-skid rms / max [mm] |")
    print("|---|---|---|")
    for label, changes in ROWS:
        cells = []
        for scenario in ("fig8-noslip", "fig8-skid"):
            config = scenario_config(scenario)
            if not any(label.startswith(start) for start in FROM_DEFAULT):
                config = variant_config(config, "mac-pose-literal")
            m = simulate(config.with_changes({"controller": changes})).metrics
            cells.append(f"{_mm(m['rms_pos_settled'])} / {_mm(m['max_pos_settled'])}")
        print(f"| {label} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
