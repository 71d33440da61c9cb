"""The round tube: section properties, stress, Euler buckling, pinned–pinned deflection."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from exo_pin.errors import ParameterError
from exo_pin.links.sections import (
    TubeSection,
    critical_load_N,
    extreme_fibre_stress_Pa,
    load_section,
    pinned_deflection_m,
)
from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params


def test_committed_section_is_the_issue_default_marked_assumed():
    sec = load_section()
    assert (sec.outer_diameter_mm, sec.wall_mm, sec.E_GPa, sec.yield_MPa) == (30, 2, 69, 276)
    text = DEFAULT_PARAMS_PATH.read_text().split("[links]")[1]
    for key in ("outer_diameter_mm", "wall_mm", "E_GPa", "yield_MPa"):
        line = next(ln for ln in text.splitlines() if ln.startswith(key))
        assert "assumed" in line, f"{key} is not marked assumed in {DEFAULT_PARAMS_PATH.name}"
    # the leg's parameter loader still reads the file with its [links] table
    assert load_params().l4_mm == pytest.approx(569.32)


def test_tube_properties_by_hand():
    """30 × 2 mm: A = π(15² − 13²) mm², I = π(15⁴ − 13⁴)/4 mm⁴, and as a difference of discs."""
    sec = TubeSection()
    assert sec.area_m2 == pytest.approx(math.pi * 56e-6, rel=1e-14)
    assert sec.second_moment_m4 == pytest.approx(math.pi * 22064 / 4 * 1e-12, rel=1e-14)
    solid = TubeSection(outer_diameter_mm=30, wall_mm=15)
    core = TubeSection(outer_diameter_mm=26, wall_mm=13)
    assert sec.second_moment_m4 == pytest.approx(
        solid.second_moment_m4 - core.second_moment_m4, rel=1e-12
    )
    assert solid.second_moment_m4 == pytest.approx(math.pi * 0.03**4 / 64, rel=1e-14)


def test_extreme_fibre_stress():
    sec = TubeSection()
    a, i, c = sec.area_m2, sec.second_moment_m4, sec.outer_radius_m
    sig = extreme_fibre_stress_Pa(sec, np.array([100.0, -100.0, 0.0]), np.array([2.0, 2.0, -3.0]))
    assert sig == pytest.approx([100 / a + 2 * c / i, -100 / a - 2 * c / i, 3 * c / i])


def test_euler_load_against_the_rayleigh_quotient():
    """π²EI/L² equals the minimum of EI∫w''²/∫w'² over pinned shapes (attained by sin)."""
    sec, length = TubeSection(), 0.56932
    x = np.linspace(0, length, 20001)
    best = np.inf
    for n in range(1, 4):
        w = np.sin(n * np.pi * x / length)
        d1, d2 = np.gradient(w, x), np.gradient(np.gradient(w, x), x)
        best = min(best, sec.EI_Nm2 * np.trapezoid(d2**2, x) / np.trapezoid(d1**2, x))
    assert critical_load_N(sec, length) == pytest.approx(best, rel=1e-5)


def test_pinned_deflection_uniform_and_point_load():
    """Midspan 5qL⁴/(384EI) under a uniform load, PL³/(48EI) under a central point load."""
    ei, length, q, p = 1196.0, 0.5, 100.0, 50.0
    s = np.linspace(0, length, 2001)
    # EI w'' = M with this package's convention: M = −q s(L−s)/2 for a load q along +n
    w = pinned_deflection_m(s, -q * s * (length - s) / 2, ei)
    assert w[1000] == pytest.approx(5 * q * length**4 / (384 * ei), rel=1e-6)
    m_point = -p * np.minimum(s, length - s) / 2
    w = pinned_deflection_m(s, m_point, ei)
    assert w[1000] == pytest.approx(p * length**3 / (48 * ei), rel=1e-6)
    assert w[0] == 0 and abs(w[-1]) < 1e-18


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("wall_mm = 20.0", r"\[links\] wall_mm = 20.0 must be at most half of outer_diameter_mm"),
        ("E_GPa = -1.0", r"\[links\] E_GPa must be finite and > 0, got -1.0"),
        ("yield_MPa = 'high'", r"\[links\] yield_MPa must be a number, however it is 'high'"),
        ("colour = 1.0", r"\[links\] unknown key\(s\) \['colour'\]"),
        ("modal_damping_ratio = 1.5", r"modal_damping_ratio must be < 1"),
    ],
)
def test_bad_section_names_the_file_and_key(tmp_path, text, match):
    doc = DEFAULT_PARAMS_PATH.read_text()
    key = text.split(" = ")[0]
    lines = [ln for ln in doc.splitlines() if not ln.startswith(key + " ")]
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n" + text + "\n")
    tomllib.loads(path.read_text())
    with pytest.raises(ParameterError, match=match) as info:
        load_section(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="parameter file not found"):
        load_section(tmp_path / "none.toml")


def test_unknown_section_still_rejected_by_the_leg_loader(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(DEFAULT_PARAMS_PATH.read_text() + "\n[colours]\nx = 1\n")
    with pytest.raises(ParameterError, match=r"unknown section \[colours\]"):
        load_params(path)
