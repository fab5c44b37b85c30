"""The optimiser's saved state, as data: ``checkpoint.npz`` (no pickle is ever loaded).

After every generation the driver writes the generation count, the population's X, F and G
and the algorithm's random generator state (pymoo >= 0.6.2 draws from
``algorithm.random_state``, a numpy Generator seeded by ``setup(seed=...)``; its PCG64 state
is stored as JSON text). On ``--resume`` the algorithm is rebuilt from its settings and seed
and replayed generation by generation with every evaluation served from the SQLite store
(nothing is simulated again), and the rebuilt population and random state must equal the
saved ones bit for bit; anything else means the folder's files do not belong together, and
the resume is refused before anything is written.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ridesim.errors import InputError
from ridesim.io.atomic import write_npz_atomic
from ridesim.io.readers import read_npz

STATE_KEYS = ("format", "generations", "X", "F", "G", "rng")
FORMAT = "ridesim-optimizer-state-1"


def save_state(path: Path, generations: int, algorithm) -> None:
    """Write the state after ``generations`` completed generations."""
    pop = algorithm.pop
    write_npz_atomic(path, {
        "format": np.array(FORMAT), "generations": np.array(generations),
        "X": pop.get("X"), "F": pop.get("F"), "G": pop.get("G"), "rng": np.array(_rng_text(algorithm)),
    })


def _rng_text(algorithm) -> str:
    return json.dumps(algorithm.random_state.bit_generator.state, sort_keys=True)


def load_state(path: Path) -> dict[str, np.ndarray]:
    """The saved state, checked for its format and shapes."""
    state = read_npz(path, "ridesim optimiser state", STATE_KEYS)
    if str(state["format"]) != FORMAT:
        raise InputError(f"{path}: not a ridesim optimiser state (format {str(state['format'])!r}, "
                         f"expected {FORMAT!r})")
    if state["generations"].ndim != 0 or int(state["generations"]) < 0:
        raise InputError(f"{path}: not a ridesim optimiser state (bad generation count)")
    if not (state["X"].ndim == state["F"].ndim == state["G"].ndim == 2):
        raise InputError(f"{path}: not a ridesim optimiser state (population arrays are not 2-D)")
    return state


def mismatches(state: dict[str, np.ndarray], algorithm) -> list[str]:
    """What differs between a rebuilt algorithm and the saved one (empty: it is exactly it)."""
    pop = algorithm.pop
    rebuilt = {"X": pop.get("X"), "F": pop.get("F"), "G": pop.get("G"), "rng": np.array(_rng_text(algorithm))}
    return [k for k, v in rebuilt.items() if not np.array_equal(state[k], v)]
