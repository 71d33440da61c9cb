"""The device judged by the muscles: static optimization of the wearer's moments with the device,
the balance and KKT conditions at every frame, the bare wearer equal to static optimization of the
ID tool's moments, a spring of zero force changing nothing, the metabolic energy as the integral
of the rate, the columns of wearer.sto, and a model without muscles skipped with a note."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.errors import WearerError
from exo_pin.mechanism.params import load_params
from exo_pin.muscles.metabolic_cost import metabolic_energy
from exo_pin.muscles.static_optimization import static_optimization
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.muscle_judge import (
    DEFAULT_RESERVE_NOTE,
    activation_objective,
    counted_actuators,
    judge_condition,
    wearer_muscles,
)
from exo_pin.wearer.muscle_report import (
    muscle_level,
    muscle_table,
    read_wearer_muscles,
)
from exo_pin.wearer.study import run_wearer_study

from .conftest import SHARED

SETUP = SHARED / "data" / "opensim" / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml"


@pytest.fixture(scope="module")
def trial():
    if not SETUP.exists():
        pytest.skip(f"shared OpenSim data not found at {SETUP} (../shared beside the project)")
    from exo_pin.wearer.trial import load_trial

    return load_trial(SETUP)


@pytest.fixture(scope="module")
def judged(trial):
    study = run_wearer_study(
        trial, load_mount(), load_params(), load_kg=20.0, stroke_check=False,
        spring=SpringLaw.from_user(2.0, 150.0, compression_only=True),
    )  # fmt: skip
    wm = wearer_muscles(trial.human.path, trial.human)
    assert wm is not None
    return study, wm, muscle_level(study, trial.id_result.events, wm)


def test_the_default_reserves_are_stated_and_span_every_unlocked_coordinate(trial) -> None:
    wm = wearer_muscles(trial.human.path, trial.human)
    assert wm is not None and wm.actuator_source == DEFAULT_RESERVE_NOTE
    free = {c.name for c in trial.human.coordinates if not c.locked}
    assert {a.coordinate for a in wm.actuators} == free
    assert len(wm.muscles) == 18
    assert any("CoordinateActuator" in a for a in wm.assumptions)


def test_muscles_and_reserves_carry_the_wearers_moments_at_every_frame(judged) -> None:
    study, _, level = judged
    assert set(level.judged) == set(study.conditions)
    for c, cm in level.judged.items():
        so = cm.so
        np.testing.assert_array_equal(so.moments, study.u(c))
        total = so.muscle_moments + so.actuator_moments
        assert np.abs(total - study.u(c))[:, so.constrained].max() <= 1e-6
        assert so.stationarity.max() <= 1e-8
        assert np.all(so.activations >= -1e-12) and np.all(so.activations <= 1 + 1e-12)
    assert all(ch.passed for ch in level.checks), [ch.line() for ch in level.checks]


def test_the_bare_wearer_is_static_optimization_of_the_id_tools_moments(trial, judged) -> None:
    _, wm, level = judged
    hm = trial.human
    so = static_optimization(wm.muscles, hm, trial.id_result.forces, trial.q, trial.v, wm.actuators)
    cm = level.judged["noexo"]
    assert np.abs(cm.so.activations - so.activations).max() <= 1e-7
    assert activation_objective(cm.so) == pytest.approx(activation_objective(so), rel=1e-9)


def test_a_spring_of_zero_force_changes_no_activation(trial, judged) -> None:
    study, wm, level = judged
    hm = trial.human
    w = level.judged["exo"].window
    zero = study.u("exo_nospring")  # the moments of the device with F ≡ 0
    cm = judge_condition(wm, hm, "zero", study.time_s, trial.q, trial.v, zero, w)
    ref = level.judged["exo_nospring"]
    assert np.abs(cm.so.activations - ref.so.activations).max() <= 1e-12
    # and the spring that acts changes them
    assert np.abs(level.judged["exo"].so.activations - ref.so.activations).max() > 1e-3


def test_the_residuals_and_the_lumbar_reserve_are_not_counted(judged) -> None:
    _, _, level = judged
    so = level.judged["noexo"].so
    counted = dict(zip(so.actuators, counted_actuators(so), strict=True))
    assert not counted["pelvis_tx_reserve"] and not counted["lumbar_extension_reserve"]
    assert counted["knee_angle_r_reserve"] and counted["ankle_angle_l_reserve"]
    # the uncounted ones are fixed by the balance: they carry the moments on their coordinates
    i = so.coordinates.index("lumbar_extension")
    j = so.actuators.index("lumbar_extension_reserve")
    np.testing.assert_allclose(so.controls[:, j], so.moments[:, i], atol=1e-8)


def test_the_metabolic_energy_over_the_window_is_the_integral_of_the_rate(judged) -> None:
    _, _, level = judged
    cm = level.judged["exo_load"]
    t = cm.so.times
    sel = (t >= cm.window[0] - 1e-9) & (t <= cm.window[1] + 1e-9)
    rate = cm.umberger.total[sel]
    energy = float(metabolic_energy(t[sel], rate))
    mean = cm.mean_rate_W_per_kg("Umberger2010") * cm.body_mass
    assert mean * (t[sel][-1] - t[sel][0]) == pytest.approx(energy, rel=1e-12)
    # the probes forbid a negative total power: no frame below the basal rate
    assert np.all(cm.umberger.total >= cm.umberger.basal - 1e-9)
    assert np.all(cm.bhargava.total >= cm.bhargava.basal - 1e-9)


def test_the_table_and_record_give_changes_against_a_and_b(judged) -> None:
    _, _, level = judged
    rec = level.summary
    row = rec.conditions["exo_load"].metabolic
    for m in ("Umberger2010", "Bhargava2004", "proxy"):
        a = rec.conditions["noexo_load"].metabolic[m].W_per_kg
        b = rec.conditions["exo_nospring_load"].metabolic[m].W_per_kg
        r = row[m].W_per_kg
        vs_a, vs_b = row[m].change_vs_a, row[m].change_vs_b
        assert vs_a is not None and vs_b is not None
        assert vs_a.pct == pytest.approx(100 * (r - a) / a, rel=1e-12)
        assert vs_b.pct == pytest.approx(100 * (r - b) / b, rel=1e-12)
        assert 1.0 < r < 20.0  # walking: a few W/kg
    assert rec.conditions["noexo"].metabolic["proxy"].change_vs_a is None  # it is the base
    assert json.loads(json.dumps(rec.record())) == rec.record()
    text = muscle_table(rec)
    assert "exo_load" in text and "Umberger2" in text and "Δa %" in text
    labels, data = level.columns
    assert "soleus_r_activation_exo" in labels and "metabolic_W_exo_load" in labels
    k = labels.index("metabolic_W_exo_load")
    np.testing.assert_array_equal(data[:, k], level.judged["exo_load"].umberger.total)


def test_a_model_without_muscles_is_skipped_with_a_note(trial, tmp_path, capsys) -> None:
    tree = ET.parse(trial.human.path)
    for fs in tree.getroot().iter("ForceSet"):
        objs = fs.find("objects")
        if objs is not None:
            for el in list(objs):
                if "Muscle" in el.tag:
                    objs.remove(el)
    bare = tmp_path / "nomuscles.osim"
    tree.write(bare)
    assert read_wearer_muscles(bare, trial.human) is None
    assert "nomuscles.osim has no muscles" in capsys.readouterr().out


def test_too_few_actuators_name_the_condition_frame_and_coordinate(trial, tmp_path) -> None:
    f = tmp_path / "hips.xml"
    f.write_text(
        "<OpenSimDocument><ForceSet><objects>"
        + "".join(
            f'<CoordinateActuator name="{c}_reserve"><coordinate>{c}</coordinate>'
            "<optimal_force>1</optimal_force></CoordinateActuator>"
            for c in ("hip_flexion_r", "hip_flexion_l")
        )
        + "</objects></ForceSet></OpenSimDocument>"
    )
    wm = wearer_muscles(trial.human.path, trial.human, [f])
    assert wm is not None and "hips.xml" in wm.actuator_source
    with pytest.raises(WearerError) as e:
        judge_condition(
            wm, trial.human, "noexo", trial.time_s, trial.q, trial.v, trial.id_result.forces,
            (trial.time_s[0], trial.time_s[-1]),
        )  # fmt: skip
    msg = str(e.value)
    assert "condition noexo" in msg and "cannot meet" in msg
    assert re.search(r"t = -?[0-9.e+-]+ s", msg) and re.search(r"coordinate '(pelvis|lumbar)", msg)


def test_the_command_writes_activation_and_metabolic_columns(tmp_path, capsys) -> None:
    if not SETUP.exists():
        pytest.skip(f"shared OpenSim data not found at {SETUP}")
    import json

    from exo_pin.cli import main
    from exo_pin.human.storage import read_storage

    assert main(["wearer", "--setup", str(SETUP), "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "The device judged by the muscles" in out and "KKT residual" in out
    sto = read_storage(tmp_path / "m" / "wearer.sto")
    rec = json.loads((tmp_path / "m" / "summary.json").read_text())["muscles"]
    for c in ("noexo", "exo", "exo_load"):
        assert f"metabolic_W_{c}" in sto.labels and f"vasti_r_activation_{c}" in sto.labels
    # the mean of the stored rate over the window is the table's W/kg
    t = sto.time
    w0, w1 = rec["window_s"]
    sel = (t >= w0 - 1e-9) & (t <= w1 + 1e-9)
    rate = sto.data[sel, sto.labels.index("metabolic_W_exo_load")]
    mean = float(metabolic_energy(t[sel], rate)) / (t[sel][-1] - t[sel][0]) / rec["body_mass_kg"]
    got = rec["conditions"]["exo_load"]["metabolic"]["Umberger2010"]["W_per_kg"]
    assert mean == pytest.approx(got, rel=1e-6)  # the .sto's 6-8 significant digits
    assert (
        main(["wearer", "--setup", str(SETUP), "--no-muscles", "--out", str(tmp_path / "n")]) == 0
    )
    capsys.readouterr()
    bare = read_storage(tmp_path / "n" / "wearer.sto")
    assert not [lab for lab in bare.labels if "activation" in lab or "metabolic" in lab]
    assert json.loads((tmp_path / "n" / "summary.json").read_text())["muscles"] is None
