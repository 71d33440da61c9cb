"""Ground reactions: OpenSim ``ExternalLoads`` files and bare GRF ``.mot`` files → loads on bodies.

An ``ExternalLoads`` ``.xml`` names a data file (``datafile``, resolved as OpenSim does: first
against the working folder, i.e. the setup's folder when run from a setup, then beside the
``.xml``) and a set of ``ExternalForce``s. Each applies a force (columns: ``force_identifier`` +
``x``/``y``/``z``, OpenSim's prefix match), at a point (``point_identifier``; the body's origin
when empty) and a torque (``torque_identifier``) to ``applied_to_body``; the force and torque are
expressed in ``force_expressed_in_body``, the point in ``point_expressed_in_body``.

The data become functions of time as in OpenSim's ``ExternalForce``: a natural cubic GCV spline
(error variance 0) with ≥ 4 rows, piecewise linear with 2–3 rows, a constant with one row.
Quantities expressed in a body are taken to ground with that body's pose at each frame
(:func:`in_ground`), which is what OpenSim's ``ExternalForce::implProduceForces`` does.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ExternalLoadsError, MotionFileError
from .filtering import gcv_spline
from .storage import Storage, read_storage

__all__ = [
    "ExternalForce",
    "ExternalLoads",
    "SampledForce",
    "in_ground",
    "read_external_loads",
    "read_grf_mot",
]

GROUND = "ground"
#: Bare GRF files: per plate the prefix "" or "<n>_" before these three identifiers.
GRF_IDENTIFIERS = ("ground_force_v", "ground_force_p", "ground_torque_")
DEFAULT_PLATE_BODIES = ("calcn_r", "calcn_l")


@dataclass(frozen=True)
class ExternalForce:
    """One OpenSim ``ExternalForce`` with its data columns resolved.

    Attributes:
        name: the ExternalForce's name.
        body: ``applied_to_body``.
        force_in: ``force_expressed_in_body`` (also the frame of the torque).
        point_in: ``point_expressed_in_body``.
        force_columns: the 3 force columns, or () when there is no force identifier.
        point_columns: the 3 point columns, or () (the force then acts at the body's origin).
        torque_columns: the 3 torque columns, or ().
    """

    name: str
    body: str
    force_in: str
    point_in: str
    force_columns: tuple[str, ...]
    point_columns: tuple[str, ...]
    torque_columns: tuple[str, ...]


@dataclass(frozen=True)
class SampledForce:
    """An ExternalForce's data evaluated at the frames, in the frames they are expressed in.

    Attributes:
        spec: the ExternalForce.
        force: (T, 3) [N] in ``spec.force_in`` (zeros when it applies no force).
        point: (T, 3) [m] in ``spec.point_in``, or None (the body's origin).
        torque: (T, 3) [N·m] in ``spec.force_in`` (zeros when it applies no torque).
    """

    spec: ExternalForce
    force: np.ndarray
    point: np.ndarray | None
    torque: np.ndarray


@dataclass(frozen=True)
class ExternalLoads:
    """A set of ExternalForces and the storage that supplies their data.

    Attributes:
        path: the ``.xml`` (or the bare GRF ``.mot``) the loads were read from.
        data: the data storage.
        forces: the enabled ExternalForces, in file order.
        disabled: names of the ExternalForces with ``isDisabled`` true (not applied).
    """

    path: Path
    data: Storage
    forces: tuple[ExternalForce, ...]
    disabled: tuple[str, ...] = ()

    @property
    def bodies(self) -> tuple[str, ...]:
        """Every body the loads name (applied to or expressed in), ground excluded."""
        named = [b for f in self.forces for b in (f.body, f.force_in, f.point_in)]
        return tuple(dict.fromkeys(b for b in named if b != GROUND))

    @property
    def pose_bodies(self) -> tuple[str, ...]:
        """The bodies whose pose :func:`in_ground` needs (body-expressed data, origin points)."""
        needed = []
        for f in self.forces:
            needed.append(f.force_in)
            needed.append(f.point_in if f.point_columns else f.body)
        return tuple(dict.fromkeys(b for b in needed if b != GROUND))

    def check_bodies(self, known: Collection[str], model: str = "the model") -> None:
        """Raise if a load names a body the model lacks.

        Raises:
            ExternalLoadsError: naming the file, the ExternalForce, the element and the body.
        """
        for f in self.forces:
            for element, body in (
                ("applied_to_body", f.body),
                ("force_expressed_in_body", f.force_in),
                ("point_expressed_in_body", f.point_in),
            ):
                if body != GROUND and body not in known:
                    raise ExternalLoadsError(
                        self.path,
                        f"ExternalForce '{f.name}' <{element}>",
                        f"body '{body}' does not exist in {model} "
                        f"(its bodies: {', '.join(sorted(known))})",
                        hint="name one of the model's bodies, e.g. calcn_r or calcn_l",
                    )

    def time_range(self) -> tuple[float, float]:
        """First and last time of the data [s]."""
        return float(self.data.time[0]), float(self.data.time[-1])

    def sample(self, times: np.ndarray) -> tuple[SampledForce, ...]:
        """Evaluate every force's functions of time at ``times`` (OpenSim's function choice)."""
        times = np.asarray(times, dtype=float)
        if not self.forces:
            return ()
        # one fit of every force's columns (the columns' splines are independent: the same
        # numbers as one fit per force, for one banded solve)
        columns = [f.force_columns + f.point_columns + f.torque_columns for f in self.forces]
        every = _time_function(self.data, [c for cols in columns for c in cols])(times)
        out = []
        at = 0
        for f, cols_f in zip(self.forces, columns, strict=True):
            values = every[:, at : at + len(cols_f)]
            at += len(cols_f)
            k = 0
            parts: dict[str, np.ndarray | None] = {}
            for key, cols in (
                ("force", f.force_columns),
                ("point", f.point_columns),
                ("torque", f.torque_columns),
            ):
                if cols:
                    parts[key] = values[:, k : k + 3]
                    k += 3
                else:
                    parts[key] = None
            zeros = np.zeros((times.size, 3))
            force, torque = parts["force"], parts["torque"]
            out.append(
                SampledForce(
                    spec=f,
                    force=zeros if force is None else force,
                    point=parts["point"],
                    torque=zeros.copy() if torque is None else torque,
                )
            )
        return tuple(out)


def _time_function(data: Storage, columns: Sequence[str]) -> Callable[[np.ndarray], np.ndarray]:
    """OpenSim's ExternalForce data functions of these columns (one fit for all of them)."""
    idx = [data.labels.index(c) for c in columns]
    y = data.data[:, idx]
    t = data.time
    if t.size == 1:
        return lambda x: np.repeat(y[:1], np.size(x), axis=0)
    if t.size <= 3:
        return lambda x: np.column_stack([np.interp(x, t, y[:, j]) for j in range(y.shape[1])])
    spline = gcv_spline(t, y, 3, data.where)
    return lambda x: np.asarray(spline(x))


def in_ground(
    sampled: SampledForce,
    poses: Mapping[str, tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sampled force, its point and torque expressed in ground.

    Args:
        sampled: the force's data at T frames.
        poses: body name → (R (T, 3, 3), p (T, 3)), each body's orientation and origin in
            ground at the frames; needed for every body other than ground the force names.

    Returns:
        (force, point, torque), each (T, 3), in ground; the point is the body origin when the
        ExternalForce names no point.
    """
    spec = sampled.spec

    def pose(body: str) -> tuple[np.ndarray, np.ndarray]:
        if body not in poses:
            raise ExternalLoadsError(
                "<external loads>",
                f"ExternalForce '{spec.name}'",
                f"no pose given for body '{body}'",
            )
        return poses[body]

    force, torque = sampled.force, sampled.torque
    if spec.force_in != GROUND:
        rot, _ = pose(spec.force_in)
        force = np.einsum("tij,tj->ti", rot, force)
        torque = np.einsum("tij,tj->ti", rot, torque)
    if sampled.point is None:
        point = pose(spec.body)[1].copy() if spec.body != GROUND else np.zeros_like(force)
    elif spec.point_in != GROUND:
        rot, origin = pose(spec.point_in)
        point = origin + np.einsum("tij,tj->ti", rot, sampled.point)
    else:
        point = sampled.point
    return force, point, torque


def _text(elem: ET.Element, tag: str, default: str = "") -> str:
    child = elem.find(tag)
    if child is None or child.text is None:
        return default
    return child.text.strip()


def _columns(
    path: Path, data: Storage, force_name: str, element: str, identifier: str
) -> tuple[str, ...]:
    if not identifier:
        return ()
    found = data.columns_with_prefix(identifier)
    if len(found) != 3:
        shown = ", ".join(found) if found else "no column"
        raise ExternalLoadsError(
            path,
            f"ExternalForce '{force_name}' <{element}>",
            f"identifier '{identifier}' matches {shown} in {data.where}; expected exactly 3 "
            f"columns '{identifier}x/y/z' (the file has {', '.join(data.labels)})",
            hint="make the identifier the common prefix of three columns of the data file",
        )
    return found


def read_external_loads(path: str | Path, working_dir: str | Path | None = None) -> ExternalLoads:
    """Read an OpenSim ``ExternalLoads`` ``.xml`` and its data file.

    Args:
        path: the ``.xml``.
        working_dir: the folder OpenSim would run in (a setup file's folder); the ``datafile``
            is looked for there first, then beside the ``.xml``.

    Raises:
        ExternalLoadsError: unreadable XML, no ``ExternalLoads`` element, no or missing data
            file, an identifier that does not match 3 columns.
        MotionFileError: the data file itself is bad (NaN, non-increasing time, …).
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise ExternalLoadsError(path, "file", f"cannot be read ({exc.strerror})") from exc
    except ET.ParseError as exc:
        raise ExternalLoadsError(path, "XML", f"is not well-formed ({exc})") from exc
    loads = root if root.tag == "ExternalLoads" else root.find("ExternalLoads")
    if loads is None:
        raise ExternalLoadsError(
            path, f"<{root.tag}>", "holds no <ExternalLoads> element (is this a GRF setup?)"
        )
    datafile = _text(loads, "datafile")
    if not datafile or datafile == "Unassigned":
        raise ExternalLoadsError(path, "<datafile>", "is empty: name the GRF .mot/.sto file")
    candidates = [Path(working_dir) / datafile] if working_dir is not None else []
    candidates.append(path.parent / datafile)
    data_path = next((c for c in candidates if c.is_file()), None)
    if data_path is None:
        raise ExternalLoadsError(
            path,
            "<datafile>",
            f"'{datafile}' not found (looked at {', '.join(str(c) for c in candidates)})",
        )
    data = read_storage(data_path)
    forces, disabled = [], []
    objects = loads.find("objects")
    for elem in [] if objects is None else objects.findall("ExternalForce"):
        name = elem.get("name", "")
        if _text(elem, "isDisabled", "false").lower() == "true":
            disabled.append(name)
            continue
        body = _text(elem, "applied_to_body")
        if not body:
            raise ExternalLoadsError(path, f"ExternalForce '{name}' <applied_to_body>", "is empty")
        ident = {k: _text(elem, f"{k}_identifier") for k in ("force", "point", "torque")}
        if not ident["force"] and not ident["torque"]:
            raise ExternalLoadsError(
                path, f"ExternalForce '{name}'", "applies neither a force nor a torque"
            )
        if ident["point"] and not ident["force"]:
            raise ExternalLoadsError(
                path, f"ExternalForce '{name}'", "names a point but no force to apply at it"
            )
        forces.append(
            ExternalForce(
                name=name,
                body=body,
                force_in=_text(elem, "force_expressed_in_body", GROUND) or GROUND,
                point_in=_text(elem, "point_expressed_in_body", GROUND) or GROUND,
                force_columns=_columns(path, data, name, "force_identifier", ident["force"]),
                point_columns=_columns(path, data, name, "point_identifier", ident["point"]),
                torque_columns=_columns(path, data, name, "torque_identifier", ident["torque"]),
            )
        )
    if not forces:
        raise ExternalLoadsError(path, "<objects>", "holds no enabled <ExternalForce>")
    return ExternalLoads(path=path, data=data, forces=tuple(forces), disabled=tuple(disabled))


def _plate_prefixes(data: Storage) -> list[str]:
    prefixes = []
    if data.columns_with_prefix(GRF_IDENTIFIERS[0]):
        prefixes.append("")
    numbered = sorted(
        {int(m.group(1)) for lab in data.labels if (m := re.match(r"(\d+)_ground_force_v", lab))}
    )
    prefixes += [f"{n}_" for n in numbered]
    return prefixes


def read_grf_mot(path: str | Path, bodies: Sequence[str] = DEFAULT_PLATE_BODIES) -> ExternalLoads:
    """A bare GRF ``.mot`` as ExternalLoads: one ExternalForce per force plate, in ground.

    Plates are found from the standard column names: ``ground_force_v?``/``ground_force_p?``/
    ``ground_torque_?`` (first plate), then ``<n>_ground_…`` in increasing ``n``. Plate ``i``
    is applied to ``bodies[i]`` (default ``calcn_r`` then ``calcn_l``).

    Raises:
        MotionFileError: the file is bad.
        ExternalLoadsError: no plate columns, more plates than bodies, or a plate lacking one
            of its 3 force, point or torque columns.
    """
    path = Path(path)
    data = read_storage(path)
    prefixes = _plate_prefixes(data)
    if not prefixes:
        raise ExternalLoadsError(
            path,
            "column labels",
            "no force-plate columns: expected ground_force_vx/vy/vz, ground_force_px/py/pz, "
            f"ground_torque_x/y/z (optionally prefixed '1_', '2_', …); found {data.labels}",
        )
    if len(prefixes) > len(bodies):
        raise ExternalLoadsError(
            path,
            "column labels",
            f"{len(prefixes)} force plates ({', '.join(p or '(none)' for p in prefixes)} "
            f"prefixes) but only {len(bodies)} bodies to apply them to ({', '.join(bodies)})",
            hint="pass one body per force plate",
        )
    forces = []
    for prefix, body in zip(prefixes, bodies, strict=False):
        name = f"plate {prefix.rstrip('_') or '0'} → {body}"
        cols = [
            _columns(path, data, name, k, prefix + ident)
            for k, ident in zip(
                ("force_identifier", "point_identifier", "torque_identifier"),
                GRF_IDENTIFIERS,
                strict=True,
            )
        ]
        forces.append(ExternalForce(name, body, GROUND, GROUND, cols[0], cols[1], cols[2]))
    return ExternalLoads(path=path, data=data, forces=tuple(forces))


def read_loads(path: str | Path, working_dir: str | Path | None = None) -> ExternalLoads:
    """An ExternalLoads ``.xml`` or a bare GRF ``.mot``/``.sto``, by the file's suffix."""
    path = Path(path)
    if path.suffix.lower() == ".xml":
        return read_external_loads(path, working_dir)
    if path.suffix.lower() in (".mot", ".sto"):
        return read_grf_mot(path)
    raise MotionFileError(path, "file", "expected an ExternalLoads .xml or a GRF .mot/.sto")
