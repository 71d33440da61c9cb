from __future__ import annotations

import dataclasses

import pytest

from exo_pin.errors import ParameterError
from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, LegParams, load_params


def test_committed_file_holds_the_spec_values():
    p = load_params()
    # The mechanism spec's table.
    assert (p.l_b_mm, p.l1_mm, p.l2_mm, p.l3_mm, p.l4_mm, p.l5_mm) == (
        100,
        133.42,
        435.49,
        410,
        569.32,
        425,
    )
    assert (p.l6_mm, p.l7_mm, p.l8_mm, p.a5_mm) == (150, 300, 300, 60)
    assert p.l6_mm + p.l7_mm == 450  # l_kt
    assert (p.m2_kg, p.m3_kg, p.m4_kg, p.m5_kg, p.m6_kg, p.m8_kg) == (9, 8, 10, 3, 4, 3)
    assert p.m7_cylinder_kg + p.m7_rod_kg == 6
    assert (p.k_N_per_mm, p.F0_N, p.k_study_opt_N_per_mm) == (2, 0, 5.7995)
    # The file and the dataclass defaults agree.
    assert p == LegParams()


def test_si_views():
    p = LegParams()
    assert p.lengths_m["l4"] == pytest.approx(0.56932)
    assert p.stroke_m == (0.3, 0.45)


def test_missing_parameter_is_named(tmp_path):
    text = DEFAULT_PARAMS_PATH.read_text().replace("l3_mm = 410.0", "")
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=r"p\.toml: missing parameter\(s\) l3_mm$"):
        load_params(f)


def test_negative_length_and_non_numeric_are_refused(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(DEFAULT_PARAMS_PATH.read_text().replace("l2_mm = 435.49", "l2_mm = -1.0"))
    with pytest.raises(
        ParameterError, match="l2_mm = -1 mm is outside its plausible range 10–2000 mm$"
    ):
        load_params(f)
    with pytest.raises(ParameterError, match="l2_mm must be > 0, however it is -1.0"):
        LegParams(l2_mm=-1.0)  # the dataclass keeps its own, looser guard
    f.write_text(DEFAULT_PARAMS_PATH.read_text().replace("k_N_per_mm = 2.0", 'k_N_per_mm = "two"'))
    with pytest.raises(ParameterError, match="k_N_per_mm must be a number, however it is 'two'"):
        load_params(f)


def test_unknown_key_and_bad_toml(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(DEFAULT_PARAMS_PATH.read_text() + "\n[geometry2]\nx = 1\n")
    with pytest.raises(ParameterError, match=r"unknown section \[geometry2\]"):
        load_params(f)
    f.write_text("l1_mm = = 3")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(f)
    with pytest.raises(ParameterError, match="parameter file not found"):
        load_params(tmp_path / "nope.toml")


def test_replace_validates():
    with pytest.raises(ParameterError, match="a5_mm must lie in"):
        LegParams().replace(a5_mm=500.0)
    with pytest.raises(ParameterError, match="unknown parameter"):
        LegParams().replace(l9_mm=1.0)
    assert LegParams().replace(a5_mm=70.0).a5_mm == 70.0
    assert dataclasses.is_dataclass(LegParams)
