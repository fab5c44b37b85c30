"""Run folders: what a run writes, in an order that makes a killed run recognisable.

``start_run`` removes the old summary.json (the folder is not complete until it is
rewritten) and stale temporary files; ``write_run_data`` writes model.xml (one file: the
road's heightfields are inline), signals.parquet and poses.npz; ``finish_run`` writes
summary.json last. Plots are drawn by the caller in between (ridesim.runs); nothing here plots.
"""

from __future__ import annotations

from pathlib import Path

from ridesim.io.atomic import _atomic, remove_stale_temporaries, write_json_atomic, write_npz_atomic, write_text_atomic


def write_signals(path: Path, signals: dict) -> None:
    """signals.parquet, one row per output sample (columns per CONTRACT.md)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({k: pa.array(v) for k, v in signals.items()})
    # page checksums let a reader tell a corrupted file from a valid one
    _atomic(path, lambda p: pq.write_table(table, p, compression="zstd", write_page_checksum=True))


def start_run(folder: Path) -> Path:
    """Make the folder; remove its old summary.json (not complete until rewritten) and stale
    temporary files."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").unlink(missing_ok=True)
    remove_stale_temporaries(folder)
    return folder


def write_run_data(folder: Path, result, model_xml: str | None = None) -> None:
    """model.xml (always, when a car was built: ``model_xml``, the scene with the road, or the
    simulated car's XML), and signals and poses of a successful run."""
    folder = Path(folder)
    if result.car is not None:
        write_text_atomic(folder / "model.xml", result.car.xml if model_xml is None else model_xml)
    if result.ok:
        write_signals(folder / "signals.parquet", result.signals)
        if result.poses:
            write_npz_atomic(folder / "poses.npz", result.poses)


def finish_run(folder: Path, summary: dict) -> None:
    """Write summary.json, last: its presence marks a complete run."""
    write_json_atomic(Path(folder) / "summary.json", summary)
