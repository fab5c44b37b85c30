"""The ISO 2631-1:1997 reading: Annex C comfort bands (edges and overlaps) and the crest-factor /
MTVV / VDV rule of clause 6.3, on known signals."""

from __future__ import annotations

import numpy as np
import pytest

from ridesim import comfort
from ridesim.comfort import (
    ADDITIONAL_METHOD,
    BASIC_METHOD,
    comfort_band,
    comfort_labels,
    iso2631_reading,
)
from ridesim.summary import iso2631_points

NOT, LITTLE, FAIRLY = "not uncomfortable", "a little uncomfortable", "fairly uncomfortable"
UNC, VERY, EXTREME = "uncomfortable", "very uncomfortable", "extremely uncomfortable"


@pytest.mark.parametrize("a_w, labels", [
    (0.0, (NOT,)),
    (0.314, (NOT,)),
    (0.315, (LITTLE,)),  # "less than 0.315" is not uncomfortable: 0.315 itself is the next band
    (0.4, (LITTLE,)),
    (0.5, (LITTLE, FAIRLY)),  # printed edges belong to their bands: overlap 0.5-0.63
    (0.55, (LITTLE, FAIRLY)),
    (0.63, (LITTLE, FAIRLY)),
    (0.631, (FAIRLY,)),
    (0.8, (FAIRLY, UNC)),
    (1.0, (FAIRLY, UNC)),
    (1.001, (UNC,)),
    (1.25, (UNC, VERY)),
    (1.6, (UNC, VERY)),
    (1.61, (VERY,)),
    (2.0, (VERY,)),  # "greater than 2" is extremely uncomfortable: 2.0 itself is not
    (2.01, (VERY, EXTREME)),
    (2.5, (VERY, EXTREME)),
    (2.51, (EXTREME,)),
    (30.0, (EXTREME,)),
])
def test_annex_c_bands_edges_and_overlaps(a_w, labels):
    assert comfort_labels(a_w) == labels
    assert comfort_band(a_w) == " / ".join(labels)


def test_every_value_has_one_or_two_labels_in_increasing_order():
    order = [label for _, _, label in comfort.COMFORT_BANDS]
    for a_w in np.linspace(0.0, 4.0, 4001):
        labels = comfort_labels(a_w)
        assert 1 <= len(labels) <= 2, a_w
        idx = [order.index(x) for x in labels]
        assert idx == sorted(idx) and (len(idx) == 1 or idx[1] == idx[0] + 1), a_w


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_bad_a_w_is_refused(bad):
    with pytest.raises(ValueError, match="a_w"):
        comfort_labels(bad)


FS = 1000.0


def reading_of(a: np.ndarray) -> dict:
    return iso2631_reading(comfort.rms(a), comfort.crest_factor(a), comfort.mtvv(a, FS), comfort.vdv(a, FS),
                           len(a) / FS)


def test_sine_crest_sqrt2_basic_method():
    t = np.arange(int(20 * FS)) / FS
    a = 0.5 * np.sin(2 * np.pi * 5.0 * t)
    r = reading_of(a)
    assert r["crest_factor"] == pytest.approx(np.sqrt(2), rel=1e-3)
    assert r["basic_method_valid"] is True
    assert r["mtvv_ratio"] == pytest.approx(1.0, rel=1e-2)
    # VDV of a sine: (3/8 A^4 T)^(1/4); over a_w T^(1/4) = (3/8)^(1/4) sqrt(2) = 1.107
    assert r["vdv_ratio"] == pytest.approx((3 / 8) ** 0.25 * np.sqrt(2), rel=1e-3)
    assert r["exceeded"] == [] and r["method"] == BASIC_METHOD
    assert r["a_w"] == pytest.approx(0.5 / np.sqrt(2), rel=1e-3)
    assert r["comfort_band"] == LITTLE and r["duration_s"] == pytest.approx(20.0)


def test_shock_crest_above_9_calls_for_the_additional_methods():
    t = np.arange(int(20 * FS)) / FS
    a = 0.05 * np.sin(2 * np.pi * 5.0 * t)
    a[int(10 * FS) : int(10 * FS) + 20] += 3.0  # a 20 ms shock
    r = reading_of(a)
    assert r["crest_factor"] > 9
    assert r["basic_method_valid"] is False
    assert r["mtvv_ratio"] > 1.5 and r["vdv_ratio"] > 1.75
    assert r["exceeded"] == ["crest_factor", "mtvv_ratio", "vdv_ratio"]
    assert r["method"] == ADDITIONAL_METHOD


def test_ratio_criteria_alone_switch_the_method():
    # crest factor below 9 but MTVV / a_w above 1.5: a burst in a quiet record (clause 6.3.3)
    r = iso2631_reading(a_w=1.0, crest=5.0, mtvv_value=1.6, vdv_value=1.0, duration_s=16.0)
    assert r["basic_method_valid"] is True and r["exceeded"] == ["mtvv_ratio"] and r["method"] == ADDITIONAL_METHOD
    r = iso2631_reading(a_w=1.0, crest=5.0, mtvv_value=1.0, vdv_value=1.76 * 2.0, duration_s=16.0)
    assert r["vdv_ratio"] == pytest.approx(1.76) and r["exceeded"] == ["vdv_ratio"]
    r = iso2631_reading(a_w=1.0, crest=9.0, mtvv_value=1.5, vdv_value=1.75 * 2.0, duration_s=16.0)
    assert r["exceeded"] == [] and r["method"] == BASIC_METHOD  # the limits themselves still pass


def test_summary_block_from_point_metrics():
    t = np.arange(int(6 * FS)) / FS
    a = 0.5 * np.sin(2 * np.pi * 5.0 * t)
    metrics = comfort.point_metrics(a, FS, 2.56, 30.0, None)
    block = iso2631_points({"front_floor": metrics}, len(a) / FS)
    r = block["front_floor"]
    assert set(r) == {"a_w", "comfort_band", "comfort_labels", "crest_factor", "basic_method_valid", "mtvv",
                      "mtvv_ratio", "vdv", "vdv_ratio", "duration_s", "exceeded", "method"}
    assert r["a_w"] == metrics["rms"] and r["crest_factor"] == metrics["crest_factor"]
    assert r["mtvv"] == metrics["mtvv"] and r["vdv"] == metrics["vdv"]
