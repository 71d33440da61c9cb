"""Perturbed valid inputs (hypothesis): every outcome is a clear error or a result that passes
its own self-checks — never a traceback, never a result that fails them silently."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from exo_pin.cli import main
from exo_pin.mechanism.param_ranges import PLAUSIBLE_RANGES
from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH

from .bad_inputs_catalogue import CSV_COLUMNS, _normal_cycle, write_csv

SETTINGS = settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _outcome_is_honest(code: int, err: str, out: str, record: Path | None) -> None:
    assert "Traceback" not in err + out and "internal error" not in err, err
    if code == 2:
        errors = [ln for ln in err.splitlines() if ": error: " in ln]
        assert len(errors) == 1, err
    elif code == 3:
        assert "self-check(s)" in err and "FAILED" in out
        assert record is None or not record.exists()  # nothing written
    else:
        assert code == 0, err
        assert "FAILED" not in out
        if record is not None:
            checks = json.loads(record.read_text())["self_checks"]
            assert checks["all_passed"] and checks["checks"]


PERTURBATIONS = st.sampled_from(
    ["none", "scale_time", "deg_to_rad", "truncate", "repeat", "nan", "noise", "shift", "flip"]
)


@SETTINGS
@given(kind=PERTURBATIONS, amount=st.floats(0.05, 0.95), seed=st.integers(0, 2**16))
def test_perturbed_gait_file(
    tmp_path_factory: pytest.TempPathFactory, kind: str, amount: float, seed: int
) -> None:
    tmp = tmp_path_factory.mktemp("gait")
    rng = np.random.default_rng(seed)
    t, cols = _normal_cycle()
    time_kind = "cycle"
    extra: list[str] = []
    if kind == "scale_time":  # a cycle in seconds of any length, events at its ends
        factor = 10 ** (amount * 8 - 3)  # 1e-3 … 1e5
        t = t * factor
        time_kind = "seconds"
        extra = ["--heel-strikes", "0", repr(float(t[-1]))]
    elif kind == "deg_to_rad":
        cols = {q: np.radians(v) for q, v in cols.items()}
    elif kind == "truncate":
        keep = max(2, int(t.size * amount))
        t, cols = np.linspace(0.0, 1.0, keep), {q: v[:keep] for q, v in cols.items()}
    elif kind == "repeat":
        m = 2 + int(amount * 3)
        n = t.size
        t = np.linspace(0.0, 1.0, m * (n - 1) + 1)
        cols = {q: np.concatenate([v[:-1]] * m + [v[-1:]]) for q, v in cols.items()}
    elif kind == "nan":
        q = rng.choice(list(cols))
        cols[q] = cols[q].copy()
        cols[q][rng.integers(0, t.size)] = math.nan
    elif kind == "noise":
        cols = {q: v + rng.normal(0.0, 10 * amount, v.size) for q, v in cols.items()}
    elif kind == "shift":  # the cycle starts elsewhere: still one closed cycle
        k = int(amount * (t.size - 1))
        cols = {q: np.concatenate([v[k:-1], v[: k + 1]]) for q, v in cols.items()}
    elif kind == "flip":
        cols["knee"] = -cols["knee"]
    write_csv(tmp / "walk.csv", t, cols)
    argv = ["gait", str(tmp / "walk.csv"), "--columns", CSV_COLUMNS, "--time-kind", time_kind]
    argv += [*extra, "--out", str(tmp / "o")]
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _run(argv)
    _outcome_is_honest(code, err.getvalue(), out.getvalue(), tmp / "o" / "walk_fourier.json")
    if kind == "repeat":
        assert code == 3 and "repeated cycles" in err.getvalue()
    if kind == "nan":
        assert code == 2 and "finite number" in err.getvalue()
    if kind == "none" or kind == "shift":
        assert code == 0, err.getvalue()


_NAMES = sorted(PLAUSIBLE_RANGES)


@SETTINGS
@given(
    name=st.sampled_from(_NAMES),
    how=st.sampled_from(["times1000", "div1000", "negate", "remove", "move", "nan", "text"]),
)
def test_perturbed_parameter_file(
    tmp_path_factory: pytest.TempPathFactory, name: str, how: str
) -> None:
    import re

    tmp = tmp_path_factory.mktemp("params")
    text = DEFAULT_PARAMS_PATH.read_text()
    line = re.search(rf"^{re.escape(name)} = ([-0-9.]+)", text, re.M)
    assert line is not None
    value = float(line.group(1))
    new = {
        "times1000": f"{name} = {value * 1000!r}",
        "div1000": f"{name} = {value / 1000!r}",
        "negate": f"{name} = {-value!r}",
        "remove": "",
        "move": "",
        "nan": f"{name} = nan",
        "text": f'{name} = "{value}"',
    }[how]
    text = text.replace(line.group(0), new, 1)
    if how == "move":
        target = "[mass]" if not name.endswith("_kg") else "[geometry]"
        text = text.replace(target, f"{target}\n{name} = {value!r}", 1)
    (tmp / "p.toml").write_text(text)
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _run(["urdf", "--params", str(tmp / "p.toml"), "--out", str(tmp / "u")])
    _outcome_is_honest(code, err.getvalue(), out.getvalue(), None)
    if code == 2:
        assert name in err.getvalue() or "TOML" in err.getvalue(), err.getvalue()
    if how in ("remove", "move", "nan", "text"):
        assert code == 2, err.getvalue()
    if code == 0:
        assert "ok     loop residual" in out.getvalue()
