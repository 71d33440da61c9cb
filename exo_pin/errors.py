"""The exception tree of exo-pin.

Every error a user can meet derives from :class:`ExoPinError`. Messages are built in the
constructors of the children that carry data, and always name the offending value, where it
came from (file, element, column, time) and what was expected.
"""

from __future__ import annotations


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


class MountError(ExoPinError):
    """A mount file (how the device sits on the wearer) is wrong or does not fit the model.

    Args:
        path: the mount file (or the shipped default's name).
        element: the section, key, body or coordinate at fault.
        problem: what is wrong and what was expected.
    """

    hint = "fix the mount file (see exo_pin/wearer/mounts/default.toml for the expected shape)"

    def __init__(self, path: object, element: str, problem: str) -> None:
        self.path = str(path)
        self.element = element
        self.problem = problem
        super().__init__(f"{self.path}: {element}: {problem}")


class WearerError(ExoPinError):
    """The device cannot follow the wearer's motion, or the wearer study's inputs disagree.

    Args:
        problem: what went wrong, with the time, the coordinates and the numbers.
        hint: what the user can do about it.
    """

    def __init__(self, problem: str, hint: str = "") -> None:
        self.problem = problem
        self.hint = hint
        super().__init__(problem)
class _FileElementError(ExoPinError):
    """A file of the human pipeline is wrong at one element (shared message shape).

    Args:
        path: the file at fault.
        element: the element, column, row or key inside the file that is wrong.
        problem: what is wrong, with the offending value, and what was expected.
        hint: one short sentence telling the user what to do (default: the class's).
    """

    hint = ""

    def __init__(self, path: object, element: str, problem: str, hint: str | None = None) -> None:
        self.path = str(path)
        self.element = element
        self.problem = problem
        if hint is not None:
            self.hint = hint
        super().__init__(f"{self.path}: {element}: {problem}")


class MotionFileError(_FileElementError):
    """An OpenSim ``.mot``/``.sto`` storage file cannot be read or contradicts the model."""

    hint = "fix the file or export it again from OpenSim (File → Save Motion)"


class ExternalLoadsError(_FileElementError):
    """An ExternalLoads ``.xml`` or its GRF data file cannot be read or is inconsistent."""

    hint = "check the ExternalForce entries against the data file's column labels"


class SetupFileError(_FileElementError):
    """An OpenSim InverseDynamicsTool setup ``.xml`` cannot be read or asks the impossible."""

    hint = "open the setup in OpenSim's Inverse Dynamics dialog or fix the named element"


class OsimModelError(ExoPinError):
    """An OpenSim ``.osim`` model cannot be read, or holds an element exo-pin cannot model.

    Args:
        path: the file at fault.
        element: the element inside the file (type and name) that is wrong.
        problem: what is wrong and what was expected.
        hint: one sentence saying what the user should do (defaults to :attr:`hint`).
    """

    hint = "Check the model in OpenSim, or remove the element named above."

    def __init__(self, path: object, element: str, problem: str, hint: str | None = None) -> None:
        self.path = str(path)
        self.element = element
        self.problem = problem
        if hint is not None:
            self.hint = hint
        super().__init__(f"{self.path}: {element}: {problem}. {self.hint}")
