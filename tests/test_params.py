"""Vehicle parameters: presets load, overrides and scale factors apply, bad input is refused."""

import subprocess
import sys

import pytest

from ridesim.errors import InputError
from ridesim.params import list_presets, load_raw, load_vehicle, parse_scale, validate


def test_presets_load_and_carry_study_values():
    assert {"baseline", "compact"} <= set(list_presets())
    v = load_vehicle("baseline")
    assert v.body.sprung_mass_kg == 1097.0
    assert v.wheelbase_m == pytest.approx(2.56)
    assert v.front.spring_rate_n_per_m == 2.13e4 and v.rear.spring_rate_n_per_m == 2.273e4
    assert v.front.damper_n_s_per_m == 1.43e3 and v.rear.damper_n_s_per_m == 0.913e3
    assert v.unsprung.total_mass_kg == 551.98


def test_static_load_eq18():
    v = load_vehicle("baseline")
    # eq 18: M_s g L_rear / (2 L) plus the corner's unsprung weight
    assert v.static_corner_load_n("front") == pytest.approx(
        1097 * 9.81 * 1.85 / (2 * 2.56) + 551.98 / 4 * 9.81
    )


def test_scale_and_set():
    v = load_vehicle("baseline", ["rear.damper_n_s_per_m=1000"], parse_scale("front_spring=0.5"))
    assert v.front.spring_rate_n_per_m == pytest.approx(2.13e4 * 0.5)
    assert v.rear.damper_n_s_per_m == 1000
    assert parse_scale(["front_spring=2,rear_damper=0.5"]) == {"front_spring": 2, "rear_damper": 0.5}


@pytest.mark.parametrize(
    "override, words",
    [
        ("body.sprung_mass_kg=-3", "body.sprung_mass_kg"),
        ("front.spring_rate_n_per_m=0", "front.spring_rate_n_per_m"),
        ("tyre.unloaded_radius_m='big'", "tyre.unloaded_radius_m"),
        ("front.hardpoints.lca_rear=[0.2, -0.4, -0.1]", "lca_front and lca_rear"),
        ("rear.hardpoints.arm_pivot=[0.0, -0.1, 0.0]", "arm_pivot"),
        ("front.wheel_mass_share=0.9", "mass shares must sum to 1"),
    ],
)
def test_bad_values_name_the_field(override, words):
    with pytest.raises(InputError, match=words.replace(".", r"\.")):
        load_vehicle("baseline", [override])


def test_unknown_and_missing_keys():
    with pytest.raises(InputError, match="unknown parameter"):
        load_vehicle("baseline", ["front.spring=1"])
    raw = load_raw("baseline")
    raw["bogus"] = 1
    with pytest.raises(InputError, match="bogus"):
        validate(raw)
    raw = load_raw("baseline")
    del raw["tyre"]["vertical_stiffness_n_per_m"]
    with pytest.raises(InputError, match=r"tyre\.vertical_stiffness_n_per_m.*Field required"):
        validate(raw)
    with pytest.raises(InputError, match="allowed range"):
        parse_scale("rear_damper=100")
    with pytest.raises(InputError, match="NAME one of"):
        parse_scale("tyre=2")
    with pytest.raises(InputError, match="neither a preset"):
        load_vehicle("no-such-car")


@pytest.mark.parametrize(
    "args",
    [
        ["--set", "body.sprung_mass_kg=-1"],
        ["--set", "nope=1"],
        ["--scale", "front_spring=-2"],
        ["--vehicle", "missing.toml"],
    ],
)
def test_cli_bad_input_exit_2_without_traceback(tmp_path, args):
    out = tmp_path / "o"
    r = subprocess.run(
        [sys.executable, "-m", "ridesim", "model", *args, "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.startswith("error:")
    assert not out.exists()


def test_a_vehicle_file_can_extend_a_preset(tmp_path):
    car = tmp_path / "mine.toml"
    car.write_text('base = "baseline"\nname = "mine"\n[front]\nspring_rate_n_per_m = 25000.0\n'
                   '[rear.hardpoints]\narm_pivot = [0.50, -0.12, 0.04]\n')
    v = load_vehicle(str(car))
    base = load_vehicle("baseline")
    assert v.name == "mine" and v.front.spring_rate_n_per_m == 25000.0
    assert v.rear.hardpoints.arm_pivot == (0.50, -0.12, 0.04)
    assert v.rear.hardpoints.spring_lower == base.rear.hardpoints.spring_lower  # merged, not replaced
    assert v.front.damper_n_s_per_m == base.front.damper_n_s_per_m and v.body == base.body
    # a file extending another file, by relative path
    child = tmp_path / "child.toml"
    child.write_text('base = "mine.toml"\n[body]\nsprung_mass_kg = 1200.0\n')
    c = load_vehicle(str(child))
    assert c.body.sprung_mass_kg == 1200.0 and c.front.spring_rate_n_per_m == 25000.0
    # errors still name the field and the range
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "baseline"\n[front]\nspring_rate_n_per_m = -3.0\n')
    with pytest.raises(InputError, match=r"front\.spring_rate_n_per_m = -3\.0.*greater than or equal to 1000"):
        load_vehicle(str(bad))
    loop = tmp_path / "loop.toml"
    loop.write_text('base = "loop.toml"\n')
    with pytest.raises(InputError, match="nested"):
        load_vehicle(str(loop))
    with pytest.raises(InputError, match="neither a preset"):
        (tmp_path / "nobase.toml").write_text('base = "no_such_preset"\n')
        load_vehicle(str(tmp_path / "nobase.toml"))


def test_the_double_wishbone_preset_extends_the_baseline():
    dw, base = load_vehicle("baseline_dw"), load_vehicle("baseline")
    assert dw.front.suspension == "double_wishbone" and dw.rear == base.rear and dw.body == base.body
    assert dw.front.spring_rate_n_per_m == base.front.spring_rate_n_per_m  # study Table 1
    with pytest.raises(InputError, match=r"front\.suspension.*unknown suspension type"):
        validate({**base.model_dump(mode="json"), "front": {**base.front.model_dump(mode="json"),
                                                             "suspension": "leaf_spring"}})


def test_scale_accepts_every_design_variable():
    from ridesim.names import DESIGN_VARIABLES

    factors = parse_scale(",".join(f"{n}=1.5" for n in DESIGN_VARIABLES))
    assert set(factors) == set(DESIGN_VARIABLES) and len(factors) == 6
    v = load_vehicle("baseline", scale=factors)
    base = load_vehicle("baseline")
    for var in DESIGN_VARIABLES.values():
        assert getattr(getattr(v, var.section), var.key) == pytest.approx(1.5 * getattr(getattr(base, var.section),
                                                                                     var.key))
    with pytest.raises(InputError, match="no rear.twist_beam_torsion|twist_beam"):
        parse_scale("twist_beam=99")
