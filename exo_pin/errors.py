"""The exception tree of exo-pin.

Every error a user can meet derives from :class:`ExoPinError`. Messages are built in the
constructors of the children that carry data, and always name the offending value, where it
came from (file, element, column, time) and what was expected.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


class ExoPinError(Exception):
    """Root of every error raised by exo-pin."""


class ParameterError(ExoPinError, ValueError):
    """A parameter is missing, non-numeric or outside its allowed range."""


class ModelFileError(ExoPinError):
    """A URDF or loop-declaration file cannot be read or is inconsistent.

    Args:
        path: the file at fault.
        element: the element, key or name inside the file that is wrong.
        problem: what is wrong and what was expected.
    """

    def __init__(self, path: object, element: str, problem: str) -> None:
        self.path = str(path)
        self.element = element
        self.problem = problem
        super().__init__(f"{self.path}: {element}: {problem}")


class ClosureError(ExoPinError):
    """The loops of the mechanism cannot close for the given joint angles.

    Args:
        angles_deg: the actuated joint angles that were asked for, by name [deg].
        condition: the violated condition, in words and numbers.
        when: where along a motion this happened (e.g. ``"at t = 0.52 s of gait.mot"``).
    """

    what = "the loops cannot close"

    def __init__(self, angles_deg: dict[str, float], condition: str, when: str = "") -> None:
        self.angles_deg = dict(angles_deg)
        self.condition = condition
        self.when = when
        shown = ", ".join(f"{k} = {v:.4g} deg" for k, v in self.angles_deg.items())
        prefix = f"{when}: " if when else ""
        super().__init__(f"{prefix}{self.what} at {shown}: {condition}")


class StrokeError(ClosureError):
    """The spring strut (CS) would have to leave its stroke ``[l7, l6 + l7]``."""

    what = "the CS cannot follow"


class GaitFileError(ExoPinError):
    """A gait file cannot be read or holds values that cannot be right."""


class OptimisationError(ExoPinError):
    """A numerical optimisation failed; carries the solver status and its log.

    Args:
        message: what failed.
        status: the solver's return status.
        log: the solver's iteration log (may be empty).
    """

    def __init__(self, message: str, status: str = "", log: str = "") -> None:
        self.status = status
        self.log = log
        text = message if not status else f"{message} (solver status: {status})"
        super().__init__(text)


class UnsupportedJointError(ExoPinError, ValueError):
    """The model has a joint that the mirror cannot reproduce.

    Args:
        joint_name: the joint's name in the model.
        joint_id: its index in ``model.joints``.
        joint_type: its Pinocchio short name, e.g. ``JointModelFreeFlyer``.
        supported: the Pinocchio short names that are supported.
    """

    def __init__(
        self, joint_name: str, joint_id: int, joint_type: str, supported: Sequence[str]
    ) -> None:
        self.joint_name = joint_name
        self.joint_id = joint_id
        self.joint_type = joint_type
        super().__init__(
            f"joint {joint_name!r} (id {joint_id}) is of type {joint_type}, which the CasADi "
            f"mirror does not support; supported types: {', '.join(supported)} "
            "(a fixed base, 1-dof revolute or prismatic joints; use a bounded 'revolute' "
            "instead of 'continuous' in the URDF)"
        )


class UnknownFrameError(ExoPinError, ValueError):
    """A frame or joint was asked for by a name or id that the model does not have.

    Args:
        kind: ``"frame"`` or ``"joint"``.
        key: the name or id that was asked for.
        known: the names that do exist.
    """

    def __init__(self, kind: str, key: object, known: Sequence[str]) -> None:
        self.kind = kind
        self.key = key
        self.known = tuple(known)
        shown = ", ".join(repr(k) for k in self.known[:30])
        more = f" … ({len(self.known)} in all)" if len(self.known) > 30 else ""
        super().__init__(f"no {kind} {key!r} in the model; known {kind}s: {shown}{more}")


class UnsupportedConstraintError(ExoPinError, ValueError):
    """A loop-closure constraint is not a 3D point coincidence in ``LOCAL_WORLD_ALIGNED``.

    Args:
        index: the constraint's position in the list given.
        problem: what is wrong and what is expected.
    """

    def __init__(self, index: int, problem: str) -> None:
        self.index = index
        self.problem = problem
        super().__init__(f"constraint {index}: {problem}")


class OutputExistsError(ExoPinError, FileExistsError):
    """A file the user named already exists and overwriting was not asked for."""

    def __init__(self, path: Path) -> None:
        self.path = path
        super().__init__(
            f"{path} already exists; pass overwrite=True (exo-pin view: --force) to replace it"
        )


class ExportError(ExoPinError):
    """The mechanism cannot be exported, or the export would overwrite a file."""
