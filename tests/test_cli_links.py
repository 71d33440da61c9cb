"""``exo-pin links``: the files, their agreement with ``exo-pin torques``, and the errors."""

from __future__ import annotations

import json

import numpy as np

from exo_pin.cli import main
from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH

ISSUE_COLUMNS = "time_s, link, station_m, N_N, V_N, M_Nm, stress_Pa".split(", ")
LINKS = ("l4", "l5", "cs_cylinder", "cs_rod")


def _read(path):
    lines = path.read_text().splitlines()
    rows = [ln.split(",") for ln in lines[1:]]
    links = np.array([r[1] for r in rows])
    nums = np.array([[float(v) for i, v in enumerate(r) if i != 1] for r in rows])
    return lines[0].split(","), links, nums


def test_links_files_agree_with_the_torques_study(tmp_path, capsys):
    opts = ["--samples", "24", "--stiffness", "5"]
    assert main(["links", *opts, "--out", str(tmp_path / "l")]) == 0
    out = capsys.readouterr().out
    assert main(["torques", *opts, "--out", str(tmp_path / "t")]) == 0
    header, links, nums = _read(tmp_path / "l" / "links.csv")
    assert header == ISSUE_COLUMNS
    assert nums.shape == (24 * 4 * 21, 6)
    assert sorted(set(links)) == sorted(LINKS)
    tq = np.loadtxt(tmp_path / "t" / "torques.csv", delimiter=",", skiprows=1)
    names = (tmp_path / "t" / "torques.csv").read_text().splitlines()[0].split(",")
    col = {n: tq[:, i] for i, n in enumerate(names)}
    np.testing.assert_array_equal(np.unique(nums[:, 0]), col["time_s"])  # the same samples
    summary = json.loads((tmp_path / "l" / "links.json").read_text())
    # l5 at A3 (its last station) carries minus the knee pin force of torques.csv
    l5 = nums[links == "l5"].reshape(24, 21, 6)
    assert np.allclose(l5[:, -1, 1], summary["links"]["l5"]["length_m"])
    beta = col["beta_rad"]
    e = np.stack([np.sin(beta), np.cos(beta)], axis=1)
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)
    f = -np.stack([col["knee_pin_force_x_N"], col["knee_pin_force_y_N"]], axis=1)
    np.testing.assert_allclose(l5[:, -1, 2], np.sum(f * e, axis=1), atol=1e-9)
    np.testing.assert_allclose(l5[:, -1, 3], np.sum(f * n, axis=1), atol=1e-9)
    assert np.max(np.abs(l5[:, [0, -1], 4])) <= 1e-9  # pinned ends carry no moment
    # links.json: peaks are the CSV's, safety factors follow from them
    for k in LINKS:
        block = nums[links == k]
        lk = summary["links"][k]
        peak = np.max(np.abs(block[:, 5]))  # the CSV holds 15 significant digits
        assert np.isclose(abs(lk["peak_stress_Pa"]["value"]), peak, rtol=1e-13, atol=0)
        assert np.isclose(lk["safety_factor_yield"], 276e6 / peak, rtol=1e-13, atol=0)
    assert (
        summary["links"]["l4"]["first_end"] == "O" and summary["links"]["l5"]["first_end"] == "A6"
    )
    flex = summary["flexible_vs_rigid"]
    assert set(flex["torque_change_pct_of_peak"]) == {"waist", "hip", "knee", "ankle"}
    assert len(summary["links"]["l4"]["flexible"]["frequencies_hz"]) == 3
    assert summary["tube_scan"][0]["outer_diameter_mm"] == 30.0
    for png in ("links_envelope_l4.png", "links_envelope_l5.png", "links_deflection.png"):
        assert (tmp_path / "l" / png).stat().st_size > 10_000
        assert f"wrote {tmp_path / 'l' / png}" in out
    assert "SF" in out and "flexible − rigid torque" in out


def test_too_few_stations(tmp_path, capsys):
    assert main(["links", "--samples", "24", "--stations", "10", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert (
        "exo-pin links: error: the number of stations along a link must be at least 21, got 10"
        in err
    )


def test_bad_links_table_names_the_file(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(DEFAULT_PARAMS_PATH.read_text().replace("wall_mm = 2.0", "wall_mm = 0.0"))
    assert main(["links", "--params", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: [links] wall_mm must be finite and > 0, got 0.0" in err
