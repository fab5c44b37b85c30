"""MF-Tyre / MF-Swift .tir property files: reading, mapping onto the tyre parameters, refusing bad files."""

from __future__ import annotations

import hashlib
import math
import re
import shutil
from pathlib import Path

import pytest

from ridesim.errors import InputError
from ridesim.params import load_vehicle
from ridesim.params.load import load_raw
from ridesim.params.tir import read_tir, tyre_values

SUBSET = Path(__file__).parent / "data" / "car205_60R15_subset.tir"


def edited(tmp_path: Path, pattern: str, replacement: str, name: str = "edited.tir") -> Path:
    """A copy of the subset file with one line (matched by ``pattern``) changed or removed."""
    text = SUBSET.read_text()
    new, count = re.subn(pattern, replacement, text, count=1, flags=re.M)
    assert count == 1, pattern
    out = tmp_path / name
    out.write_text(new)
    return out


def test_read_tir_sections_keys_and_types():
    sections = read_tir(SUBSET)
    assert sections["MDI_HEADER"]["FILE_TYPE"] == "tir"
    assert sections["UNITS"]["LENGTH"] == "meter"
    assert sections["MODEL"]["FITTYP"] == 62.0
    assert sections["DIMENSION"]["UNLOADED_RADIUS"] == 0.3135  # the $ comment is dropped
    assert sections["VERTICAL"]["BOTTOM_STIFF"] == 2e6


def test_read_tir_is_case_insensitive(tmp_path):
    path = tmp_path / "lower.tir"
    path.write_text("[dimension]\nunloaded_radius = 0.3 ! a comment\n[Units]\nLength = 'meter'\n")
    assert read_tir(path) == {"DIMENSION": {"UNLOADED_RADIUS": 0.3}, "UNITS": {"LENGTH": "meter"}}


def test_public_subset_maps_onto_the_tyre():
    values = tyre_values(SUBSET)
    expected = {
        "unloaded_radius_m": 0.3135, "width_m": 0.205, "rim_radius_m": 0.1905,
        "vertical_stiffness_n_per_m": 209651.5, "vertical_damping_n_s_per_m": 500.0, "nominal_load_n": 4000.0,
        "quadratic_stiffness_coeff": 15.416, "bottom_offset_m": 0.01, "bottom_stiffness_n_per_m": 2e6,
        "belt_mass_kg": 7.698, "belt_frequency_hz": 76.63, "belt_damping_ratio": 0.04881,
        "tandem_base_ratio": 0.8328, "cam_semi_length_ratio": 1.4634, "cam_semi_height_ratio": 0.9551,
        "cam_exponent": 1.5257,
    }
    for name, value in expected.items():
        assert values[name] == value, name
    assert values["file"] == str(SUBSET.resolve())
    assert values["file_sha256"] == hashlib.sha256(SUBSET.read_bytes()).hexdigest()
    assert values.extra["Q_RA1"] == 0.6715 and values.extra["Q_RA2"] == 0.7308
    assert values.extra["FITTYP"] == 62.0 and values.extra["USE_MODE"] == 114.0


def test_contact_length_matches_the_mf_formula_at_the_nominal_load():
    values = tyre_values(SUBSET)
    r0, delta = values["unloaded_radius_m"], values.extra["nominal_deflection_m"]
    # the MF vertical law carries FNOMIN at that deflection
    q2 = values["quadratic_stiffness_coeff"]
    q1 = math.sqrt((values["vertical_stiffness_n_per_m"] * r0 / values["nominal_load_n"]) ** 2 - 4 * q2)
    assert values["nominal_load_n"] * (q1 * delta / r0 + q2 * (delta / r0) ** 2) == pytest.approx(4000.0)
    rho = delta / r0
    mf = r0 * (0.7308 * rho + 0.6715 * math.sqrt(rho))
    assert values["contact_half_length_coeff"] * math.sqrt(r0 * delta) == pytest.approx(mf, rel=1e-12)
    assert 0.06 < mf < 0.08  # half of a 12-16 cm contact patch


def test_vehicle_toml_with_a_tyre_file(tmp_path):
    shutil.copy(SUBSET, tmp_path / "car.tir")
    toml = tmp_path / "car.toml"
    toml.write_text('base = "baseline"\nname = "tir car"\n[tyre]\nfile = "car.tir"\n'
                    'vertical_stiffness_n_per_m = 150000.0\n')
    vehicle = load_vehicle(str(toml))
    tyre = vehicle.tyre
    assert tyre.unloaded_radius_m == 0.3135
    assert tyre.vertical_stiffness_n_per_m == 209651.5  # the file wins over the table
    assert tyre.quadratic_stiffness_coeff == 15.416 and tyre.rim_radius_m == 0.1905
    assert tyre.file == str((tmp_path / "car.tir").resolve())
    assert tyre.file_sha256 == hashlib.sha256(SUBSET.read_bytes()).hexdigest()
    assert vehicle.name == "tir car"


def test_keys_the_file_lacks_stay(tmp_path):
    path = edited(tmp_path, r"^ELLIPS_ORDER.*\n", "")
    toml = tmp_path / "car.toml"
    toml.write_text(f'base = "baseline"\n[tyre]\nfile = "{path.name}"\n')
    raw = load_raw(str(toml))
    assert raw["tyre"]["cam_exponent"] == load_raw("baseline")["tyre"]["cam_exponent"]
    assert raw["tyre"]["cam_semi_length_ratio"] == 1.4634


def test_load_vehicle_tyre_file_argument(tmp_path, monkeypatch):
    shutil.copy(SUBSET, tmp_path / "car.tir")
    monkeypatch.chdir(tmp_path)
    vehicle = load_vehicle("baseline", tyre_file="car.tir", overrides=["tyre.vertical_damping_n_s_per_m=300"])
    assert vehicle.tyre.unloaded_radius_m == 0.3135
    assert vehicle.tyre.vertical_damping_n_s_per_m == 300.0  # --set still applies after the file
    assert vehicle.tyre.file == str((tmp_path / "car.tir").resolve())
    baseline = load_vehicle("baseline")
    assert vehicle.body == baseline.body and vehicle.tyre != baseline.tyre


def test_a_missing_tyre_file_names_the_vehicle_file(tmp_path):
    toml = tmp_path / "car.toml"
    toml.write_text('base = "baseline"\n[tyre]\nfile = "nowhere.tir"\n')
    with pytest.raises(InputError, match=r"car\.toml.*tyre\.file.*nowhere\.tir"):
        load_vehicle(str(toml))


def test_a_bad_tyre_file_names_both_files(tmp_path):
    path = edited(tmp_path, r"^UNLOADED_RADIUS .*$", "UNLOADED_RADIUS = 5")
    toml = tmp_path / "car.toml"
    toml.write_text(f'base = "baseline"\n[tyre]\nfile = "{path}"\n')  # an absolute path
    with pytest.raises(InputError, match=r"car\.toml: tyre\.file = .*edited\.tir(.|\n)*UNLOADED_RADIUS = 5"):
        load_vehicle(str(toml))


def test_required_key_missing(tmp_path):
    path = edited(tmp_path, r"^VERTICAL_STIFFNESS.*\n", "")
    with pytest.raises(InputError) as exc:
        tyre_values(path)
    message = str(exc.value)
    assert str(path) in message and "[VERTICAL] VERTICAL_STIFFNESS is missing" in message
    assert "[20000, 2e+06]" in message


def test_value_not_a_number(tmp_path):
    path = edited(tmp_path, r"^WIDTH .*$", "WIDTH = wide   $ not a number")
    with pytest.raises(InputError, match=r"edited\.tir(.|\n)*\[DIMENSION\] WIDTH = 'wide' is not a number"):
        tyre_values(path)


def test_value_out_of_range(tmp_path):
    path = edited(tmp_path, r"^UNLOADED_RADIUS .*$", "UNLOADED_RADIUS = 5")
    with pytest.raises(InputError) as exc:
        tyre_values(path)
    message = str(exc.value)
    assert str(path) in message
    assert "[DIMENSION] UNLOADED_RADIUS = 5 is outside the allowed range [0.15, 0.6] m" in message


def test_cross_check_named_by_tir_key(tmp_path):
    path = edited(tmp_path, r"^Q_FZ2 .*$", "Q_FZ2 = 90")
    with pytest.raises(InputError, match=r"\[VERTICAL\] Q_FZ2 \(quadratic_stiffness_coeff\) = 90"):
        tyre_values(path)


def test_truncated_mid_line(tmp_path):
    text = SUBSET.read_bytes()
    cut = text.index(b"VERTICAL_STIFFNESS") + len(b"VERTICAL_STIFF")
    path = tmp_path / "cut.tir"
    path.write_bytes(text[:cut])
    with pytest.raises(InputError, match=r"cut\.tir, line \d+: malformed line"):
        tyre_values(path)


def test_truncated_after_a_value_misses_keys(tmp_path):
    text = SUBSET.read_bytes()
    path = tmp_path / "cut.tir"
    path.write_bytes(text[: text.index(b"VERTICAL_DAMPING")])
    with pytest.raises(InputError, match=r"cut\.tir(.|\n)*VERTICAL_DAMPING is missing"):
        tyre_values(path)


@pytest.mark.parametrize("data", [bytes(range(256)) * 4, b"\x89PNG\r\n\x1a\n" + bytes(64), b"", b"   \n! only\n"])
def test_binary_or_empty_file(tmp_path, data):
    path = tmp_path / "garbage.tir"
    path.write_bytes(data)
    with pytest.raises(InputError, match=r"garbage\.tir"):
        read_tir(path)


def test_unreadable_file(tmp_path):
    with pytest.raises(InputError, match=r"nothing\.tir: cannot read"):
        tyre_values(tmp_path / "nothing.tir")
    with pytest.raises(InputError, match="cannot read"):
        tyre_values(tmp_path)  # a folder


def test_units_other_than_si_are_refused(tmp_path):
    path = edited(tmp_path, r"^LENGTH .*$", "LENGTH = 'mm'")
    with pytest.raises(InputError, match=r"edited\.tir: only SI units.*\[UNITS\] LENGTH = 'mm'"):
        tyre_values(path)


def test_missing_units_section_is_refused(tmp_path):
    path = edited(tmp_path, r"^\[UNITS\]\n(.*\n){5}", "")
    with pytest.raises(InputError, match=r"\[UNITS\] LENGTH missing"):
        tyre_values(path)


@pytest.mark.parametrize("line, reason", [
    ("WIDTH = 'open", "no closing quote"),
    ("WIDTH =", "no value"),
    ("= 3", "expected KEY = value"),
    ("[DIM", "malformed section header"),
    ("WIDTH = 0.2", "given twice"),
])
def test_malformed_lines_name_the_line(tmp_path, line, reason):
    path = edited(tmp_path, r"^(RIM_RADIUS .*)$", r"\1\n" + line)
    number = path.read_text().split("\n").index(line) + 1
    with pytest.raises(InputError, match=rf"edited\.tir, line {number}: .*{re.escape(reason)}"):
        read_tir(path)


def test_the_q_ra_pair(tmp_path):
    path = edited(tmp_path, r"^Q_RA2 .*\n", "")
    with pytest.raises(InputError, match=r"\[CONTACT_PATCH\] Q_RA2 is missing"):
        tyre_values(path)
    both = edited(tmp_path, r"^Q_RA1 .*\nQ_RA2 .*\n", "", name="no_ra.tir")
    assert "contact_half_length_coeff" not in tyre_values(both)


def test_wrong_file_type(tmp_path):
    path = edited(tmp_path, r"^FILE_TYPE .*$", "FILE_TYPE = 'adm'")
    with pytest.raises(InputError, match="FILE_TYPE = 'adm'"):
        tyre_values(path)


def test_data_tables_are_skipped(tmp_path):
    path = edited(tmp_path, r"^(\[CONTACT_PATCH\])$", "[SHAPE]\n{radial width}\n 1.0 0.0\n 1.0 0.4\n\\1")
    assert tyre_values(path)["cam_exponent"] == 1.5257
