"""The one exception tree: every exception of the package lives in errors.py and carries a hint."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import exo_pin
from exo_pin import errors
from exo_pin.cli import main
from exo_pin.errors import ClosureError, ExoPinError, ParameterError, StrokeError
from exo_pin.mechanism.closure import solve_closure

ERROR_CLASSES = [
    c for _, c in inspect.getmembers(errors, inspect.isclass) if issubclass(c, ExoPinError)
]


def test_every_exception_of_the_package_is_defined_in_errors_py() -> None:
    elsewhere = []
    for info in pkgutil.walk_packages(exo_pin.__path__, "exo_pin."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if inspect.isclass(obj) and issubclass(obj, Exception) and not issubclass(obj, Warning):
                if obj.__module__ == info.name and info.name != "exo_pin.errors":
                    elsewhere.append(f"{info.name}.{name}")
    assert not elsewhere, f"exceptions outside exo_pin/errors.py: {elsewhere}"
    assert len(ERROR_CLASSES) >= 12


@pytest.mark.parametrize("cls", ERROR_CLASSES, ids=lambda c: c.__name__)
def test_every_error_carries_a_hint(cls: type[ExoPinError]) -> None:
    assert isinstance(cls.hint, str)
    assert "--" not in cls.hint, f"{cls.__name__}'s hint names a command-line flag"


def test_a_hint_can_be_given_to_the_constructor() -> None:
    assert ParameterError("x must be > 0").hint == ParameterError.hint
    err = ParameterError("x must be > 0", hint="use 1")
    assert (str(err), err.hint, ParameterError.hint != "use 1") == ("x must be > 0", "use 1", True)


def test_the_command_prints_the_hint_of_a_stroke_error(leg, tmp_path, capsys) -> None:
    """A knee hyperextended by 5-15 deg stretches the CS beyond its stroke (451.67 mm at -10)."""
    with pytest.raises(StrokeError) as info:
        solve_closure(leg, np.radians([0.0, 0.0, -10.0, 0.0]))
    assert isinstance(info.value, ClosureError) and "stroke" in info.value.hint
    t = np.linspace(0.0, 1.0, 101)
    header = "deep_knee\nversion=1\nnRows=101\nnColumns=5\ninDegrees=yes\nendheader\n"
    rows = ["time\tpelvis_tilt\thip_flexion_r\tknee_angle_r\tankle_angle_r"] + [
        f"{ti:.4f}\t0\t{20 * np.cos(2 * np.pi * ti):.4f}\t{10 + 5 * np.cos(2 * np.pi * ti):.4f}\t0"
        for ti in t
    ]
    gait = tmp_path / "hyperextended_knee.mot"
    gait.write_text(header + "\n".join(rows) + "\n")
    code = main(["torques", "--gait", str(gait), "--samples", "20", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "the CS cannot follow" in err
    assert f"  hint: {StrokeError.hint}" in err
    assert "  on the command line: --no-stroke-check (computes anyway)" in err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("2", "x must be a number, however it is '2'"),
        (True, "x must be a number, however it is True"),
        (float("nan"), "x must be finite, however it is nan"),
    ],
)
def test_the_shared_number_check(value: object, message: str) -> None:
    from exo_pin.checks import finite_number, positive

    with pytest.raises(ParameterError) as info:
        finite_number("x", value)
    assert str(info.value) == message
    assert finite_number("x", np.float32(1.5)) == 1.5 and positive("x", 3) == 3.0
    for bad in (0.0, -1.0, float("inf"), value):
        with pytest.raises(ParameterError, match=r"^x must be a positive number, however it is "):
            positive("x", bad)
