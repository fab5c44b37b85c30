"""Test helper: read rerun recordings back with rerun 0.41 RrdReader (the reading API changed three
times: load_recording was removed in 0.29). Not part of the package: only the tests read recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_rrd(path: Path) -> dict[str, dict]:
    """{entity path: {"sim_time": seconds (or None for static data), component name: values}}.

    Component columns are named as rerun names them, e.g. ``Scalars:scalars`` or
    ``Transform3D:translation``; values are Python lists, one per logged row.
    """
    from rerun.chunk import RrdReader

    out: dict[str, dict] = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        batch = chunk.to_record_batch()
        entry = out.setdefault(chunk.entity_path, {})
        names = batch.schema.names
        if "sim_time" in names:
            ns = batch.column("sim_time").cast("int64").to_numpy()
            entry["sim_time"] = np.concatenate([entry.get("sim_time", np.empty(0)), ns / 1e9])
        for name in names:
            if ":" in name:
                entry.setdefault(name, []).extend(batch.column(name).to_pylist())
    return out


def recording_ids(path: Path) -> list[tuple[str, str]]:
    """(application id, recording id) of each recording in the file."""
    from rerun.chunk import RrdReader

    return [(r.application_id, r.recording_id) for r in RrdReader(str(path)).recordings()]
