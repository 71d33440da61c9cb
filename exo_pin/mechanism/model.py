"""Load a URDF plus its loop-closure declaration into one :class:`Mechanism`.

The URDF is the kinematic tree; a JSON sidecar (``<name>.loops.json``) declares which pairs
of frames must coincide (revolute pins in the mechanism's plane), which joints are actuated and
a reference assembly that seeds the numeric closure. :func:`load_mechanism` works for any such
pair of files. It names no joint of any particular mechanism; the leg is
:mod:`exo_pin.mechanism.leg`.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ModelFileError, UnknownFrameError
from .joints import JOINT_TYPES, is_prismatic

__all__ = ["Loop", "Mechanism", "load_mechanism"]

_PLANE_ROWS = {"xz": (0, 2), "xy": (0, 1), "yz": (1, 2)}


@dataclass(frozen=True)
class Loop:
    """One declared loop closure: two frames whose origins must coincide.

    Attributes:
        name: the loop's name in the declaration.
        frame_a, frame_b: the two frame names; reaction forces are reported on ``frame_a``'s body.
        frame_a_id, frame_b_id: their ids in the Pinocchio model.
    """

    name: str
    frame_a: str
    frame_b: str
    frame_a_id: int
    frame_b_id: int


@dataclass(frozen=True, eq=False)
class Mechanism:
    """A closed-loop mechanism: a Pinocchio tree, its loop closures and its joint map.

    Attributes:
        model: the tree as a ``pin.Model`` (one coordinate per joint).
        constraint_models: one ``CONTACT_3D`` ``RigidConstraintModel`` per loop
            (``LOCAL_WORLD_ALIGNED``; residual = anchor a − anchor b in the world frame).
        loops: the declared loops, in declaration order.
        joint_names: every joint's name, in the model's order.
        actuated: names of the actuated (independent) joints, in declaration order.
        passive: names of the other joints, in the model's order.
        plane_rows: the two world axes of the mechanism's plane (the rows kept of each 3D loop).
        q_reference: a reference assembly, shape ``(nq,)``.
        spring_joint: the prismatic joint carrying a spring, if declared.
        spring_reference_length_m: the spring's reference length [m], if declared.
        urdf_path, loops_path: where it was read from (``None`` for in-memory text).
        urdf_text: the URDF the model was built from (for drawing and exporting).
        source: where the mechanism came from, in words (file names or the generator).
    """

    model: pin.Model
    constraint_models: Any
    loops: tuple[Loop, ...]
    joint_names: tuple[str, ...]
    actuated: tuple[str, ...]
    passive: tuple[str, ...]
    plane_rows: tuple[int, int]
    q_reference: NDArray[np.float64]
    spring_joint: str | None = None
    spring_reference_length_m: float | None = None
    urdf_path: Path | None = None
    loops_path: Path | None = None
    urdf_text: str = ""
    source: str = ""
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def idx_q(self, joint: str) -> int:
        """Index of ``joint``'s coordinate in ``q`` (and in ``v``: every joint has one dof)."""
        try:
            return self._index[joint]
        except KeyError:
            raise UnknownFrameError("joint", joint, self.joint_names) from None

    @property
    def actuated_idx(self) -> NDArray[np.intp]:
        """Indices of the actuated joints in ``q``/``v``, in :attr:`actuated` order."""
        return np.array([self.idx_q(j) for j in self.actuated], dtype=np.intp)

    @property
    def passive_idx(self) -> NDArray[np.intp]:
        """Indices of the passive joints in ``q``/``v``, in :attr:`passive` order."""
        return np.array([self.idx_q(j) for j in self.passive], dtype=np.intp)

    @property
    def n_constraints(self) -> int:
        """Number of independent (in-plane) loop equations: two per loop."""
        return 2 * len(self.loops)

    def new_data(self) -> pin.Data:
        """A fresh ``pin.Data`` for :attr:`model`."""
        return self.model.createData()


def _read_loops(loops_path: Path, text: str | None = None) -> dict[str, Any]:
    if text is None:
        try:
            text = loops_path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ModelFileError(loops_path, "file", "loop declaration not found") from None
        except IsADirectoryError:
            raise ModelFileError(
                loops_path, "file", "is a folder: give the .loops.json file"
            ) from None
        except UnicodeDecodeError:
            raise ModelFileError(
                loops_path, "file", "not a text file (binary?): expected a .loops.json"
            ) from None
        except OSError as exc:
            raise ModelFileError(loops_path, "file", f"cannot be read ({exc.strerror})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(
            loops_path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}"
        ) from None
    if not isinstance(doc, dict):
        raise ModelFileError(loops_path, "top level", "expected a JSON object")
    for key in ("loops", "actuated"):
        if key not in doc:
            raise ModelFileError(loops_path, key, "missing key")
    if not isinstance(doc["loops"], list) or not doc["loops"]:
        raise ModelFileError(loops_path, "loops", "expected a non-empty list of loops")
    return doc


def _read_urdf(urdf_path: Path) -> str:
    try:
        return urdf_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ModelFileError(urdf_path, "file", "URDF not found") from None
    except IsADirectoryError:
        raise ModelFileError(urdf_path, "file", "is a folder: give the .urdf file") from None
    except UnicodeDecodeError:
        raise ModelFileError(
            urdf_path, "file", "not a text file (binary?): expected a URDF"
        ) from None
    except OSError as exc:
        raise ModelFileError(urdf_path, "file", f"cannot be read ({exc.strerror})") from None


def _build_model(urdf_text: str, label: Path | str) -> pin.Model:
    try:
        ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ModelFileError(label, f"line {exc.position[0]}", f"malformed XML: {exc}") from None
    try:
        return pin.buildModelFromXML(urdf_text)
    except (RuntimeError, ValueError) as exc:
        raise ModelFileError(label, "robot", f"Pinocchio cannot build a model: {exc}") from None


def load_mechanism(
    urdf_path: str | Path,
    loops_path: str | Path | None = None,
    *,
    urdf_text: str | None = None,
    loops_text: str | None = None,
    source: str = "",
) -> Mechanism:
    """Load any URDF and its loop declaration.

    Args:
        urdf_path: the URDF file (used for messages only when ``urdf_text`` is given).
        loops_path: the JSON loop declaration; default ``<urdf stem>.loops.json`` beside it.
        urdf_text: the URDF as text, instead of reading ``urdf_path``.
        loops_text: the loop declaration as text, instead of reading ``loops_path``.
        source: where the mechanism comes from, in words (default: the two paths).

    Raises:
        ModelFileError: a file is missing or malformed, a loop names a frame that does not exist
            or whose two frames sit on one body, a joint is not a 1-dof revolute/prismatic joint,
            or a named joint does not exist. The message names the file and the element.
    """
    urdf_path = Path(urdf_path)
    loops_path = (
        Path(loops_path) if loops_path is not None else urdf_path.with_suffix(".loops.json")
    )
    text = urdf_text if urdf_text is not None else _read_urdf(urdf_path)
    model = _build_model(text, urdf_path)
    doc = _read_loops(loops_path, loops_text)

    names = tuple(model.names[i] for i in range(1, model.njoints))
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if kind not in JOINT_TYPES:
            raise ModelFileError(
                urdf_path,
                f'joint "{model.names[i]}"',
                f"type {kind} is not supported; use revolute (with limits, not continuous) "
                "or prismatic joints",
            )
    index = {model.names[i]: model.joints[i].idx_q for i in range(1, model.njoints)}

    plane = doc.get("plane", "xz")
    if plane not in _PLANE_ROWS:
        raise ModelFileError(loops_path, "plane", f"{plane!r} is not one of {sorted(_PLANE_ROWS)}")

    frame_names = [f.name for f in model.frames]
    loops: list[Loop] = []
    constraints = pin.StdVec_RigidConstraintModel()
    for k, entry in enumerate(doc["loops"]):
        where = f"loops[{k}]"
        if not isinstance(entry, dict) or "frame_a" not in entry or "frame_b" not in entry:
            raise ModelFileError(loops_path, where, "each loop needs 'frame_a' and 'frame_b'")
        name = str(entry.get("name", f"loop{k}"))
        if entry.get("type", "pin") != "pin":
            raise ModelFileError(
                loops_path, f"{where} ({name}).type", "only 'pin' loops are supported"
            )
        ids = []
        for key in ("frame_a", "frame_b"):
            fname = entry[key]
            if fname not in frame_names:
                raise ModelFileError(
                    loops_path,
                    f"{where} ({name}).{key}",
                    f"frame {fname!r} does not exist in {urdf_path.name}",
                )
            ids.append(model.getFrameId(fname))
        fa, fb = model.frames[ids[0]], model.frames[ids[1]]
        if fa.parentJoint == fb.parentJoint:
            raise ModelFileError(
                loops_path,
                f"{where} ({name})",
                f"frames {entry['frame_a']!r} and {entry['frame_b']!r} sit on one body "
                f"(joint {model.names[fa.parentJoint]!r}): the loop closes nothing",
            )
        cm = pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D,
            model,
            fa.parentJoint,
            fa.placement,
            fb.parentJoint,
            fb.placement,
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        )
        cm.name = name
        constraints.append(cm)
        loops.append(Loop(name, entry["frame_a"], entry["frame_b"], ids[0], ids[1]))

    actuated = tuple(doc["actuated"])
    for j in actuated:
        if j not in index:
            raise ModelFileError(
                loops_path, "actuated", f"joint {j!r} does not exist; joints are {list(names)}"
            )
    passive = tuple(n for n in names if n not in actuated)
    if len(passive) != 2 * len(loops):
        raise ModelFileError(
            loops_path,
            "actuated",
            f"{len(names)} joints, {len(actuated)} actuated and {len(loops)} planar loops leave "
            f"{len(names) - len(actuated) - 2 * len(loops)} free coordinates; "
            "expected every non-actuated joint to be fixed by the loops",
        )

    q_ref = pin.neutral(model).copy()
    for j, value in doc.get("reference_configuration", {}).items():
        if j not in index:
            raise ModelFileError(loops_path, f"reference_configuration.{j}", "no such joint")
        q_ref[index[j]] = float(value)

    spring = doc.get("spring")
    spring_joint = spring_len = None
    if spring is not None:
        spring_joint = spring.get("joint")
        if spring_joint not in index or not is_prismatic(
            model.joints[model.getJointId(spring_joint)].shortname()
        ):
            raise ModelFileError(
                loops_path,
                "spring.joint",
                f"{spring_joint!r} is not a prismatic joint of the model",
            )
        spring_len = float(spring["reference_length_m"])

    return Mechanism(
        model=model,
        constraint_models=constraints,
        loops=tuple(loops),
        joint_names=names,
        actuated=actuated,
        passive=passive,
        plane_rows=_PLANE_ROWS[plane],
        q_reference=q_ref,
        spring_joint=spring_joint,
        spring_reference_length_m=spring_len,
        urdf_path=urdf_path if urdf_text is None else None,
        loops_path=loops_path if loops_text is None else None,
        urdf_text=text,
        source=source or f"{urdf_path} and {loops_path}",
        _index=index,
    )
