"""The tyre experiment of ridesim's stated uncertainty on an obstacle: the spread of f1..f12 when the fitted ring's
poorly pinned parameters move within what its fit allows (ridesim.tyre.ringmap.RING_VARIANTS),
each run with the ``ringmap`` reference. The study report shows it beside every bump number.
"""

from __future__ import annotations

from dataclasses import replace

from ridesim.names import OBJECTIVES
from ridesim.sim.iterated import simulate
from ridesim.summary import study_objectives
from ridesim.tyre.ringmap import RING_VARIANTS


def objective_band(vehicle, road, cfg) -> dict:
    """f1..f12 of the ringmap reference with the nominal ring and with each ring variant, and per
    objective the lowest and highest ratio of a variant to the nominal: ``{"nominal": {...},
    "variants": {name: {...}}, "low": {f: ratio}, "high": {f: ratio}}``. Raises RunFailed-like
    errors as a failed run's reason (RuntimeError) when a variant's run fails."""
    cfg = replace(cfg, tyre_model="ringmap")
    runs = {}
    for variant in RING_VARIANTS:
        result = simulate(vehicle, road, cfg, variant=variant)
        if not result.ok:
            raise RuntimeError(f"the {variant} ring's run failed: {result.error}")
        runs[variant], _ = study_objectives(result, vehicle, cfg)
    nominal = runs.pop("nominal")
    names = [o.name for o in OBJECTIVES]
    ratios = {f: [runs[v][f] / nominal[f] for v in runs] for f in names}
    return {"nominal": nominal, "variants": runs, "low": {f: min(r) for f, r in ratios.items()},
            "high": {f: max(r) for f, r in ratios.items()}}
