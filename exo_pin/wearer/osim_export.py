"""The device's front chain and the load as an OpenSim model, and the augmented ground loads.

OpenSim cannot hold the device's rear chain (two in-plane pin loops with axial play), but it can
hold everything that matters when the rear chain is massless and the spring is off: the front
chain's links and the load ride rigidly on the segments they are strapped to. So
:func:`wearer_osim_text` writes the wearer's ``.osim`` plus one ``Body`` per front-chain part
(and the load), each fixed to its human segment by a ``WeldJoint``: a uniform slender rod between
the device's points at the reference pose (every coordinate 0) or a point mass. The parts are
rebuilt from the mount, the parameters and each leg's reference points, not read back from the
Pinocchio model, so that OpenSim checks where :func:`~exo_pin.wearer.device.build_wearer` put
them. :func:`write_external_loads` writes ground loads given per frame (the PointLoads of
:func:`~exo_pin.wearer.loads.augment`: force, point and torque in ground) as a GRF ``.mot`` and
its ``ExternalLoads`` ``.xml``.

The package writes text only: it never imports ``opensim``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ExportError
from ..human.osim import PointLoad
from .device import WearerModel

__all__ = [
    "DevicePart",
    "device_parts",
    "external_loads_text",
    "grf_mot_text",
    "wearer_osim_text",
    "write_external_loads",
    "write_wearer_osim",
]

REAR_MASSES = ("m5_kg", "m6_kg", "m7_cylinder_kg", "m7_rod_kg")
"""The rear chain's masses: an OpenSim export needs them zero (it holds the front chain only)."""


@dataclass(frozen=True)
class DevicePart:
    """One added body, in the frame of the human body it is welded to.

    Attributes:
        name: the OpenSim body's name (``exo_<side>_<part>`` or ``exo_load``).
        body: the human body it is welded to.
        mass_kg: its mass.
        com_m: its centre of mass in ``body``'s frame [m].
        inertia_kgm2: ``Ixx Iyy Izz Ixy Ixz Iyz`` about the centre of mass, ``body``'s axes.
    """

    name: str
    body: str
    mass_kg: float
    com_m: NDArray[np.float64]
    inertia_kgm2: NDArray[np.float64]


def _rod(mass: float, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """A uniform slender rod's inertia about its centre (``m·l²/12`` across it)."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length == 0.0:
        return np.zeros((3, 3))
    u = d / length
    return mass * length**2 / 12.0 * (np.eye(3) - np.outer(u, u))


def device_parts(wm: WearerModel) -> list[DevicePart]:
    """The front chain's links (per leg) and the load, as bodies on the human segments.

    Raises:
        ExportError: the rear chain has mass (OpenSim's model cannot carry it).
    """
    P = wm.params
    heavy = {n: getattr(P, n) for n in REAR_MASSES if getattr(P, n) != 0.0}
    if wm.legs and heavy:
        listed = ", ".join(f"{n} = {v:g}" for n, v in heavy.items())
        raise ExportError(
            f"the OpenSim export holds the device's front chain only, but the rear chain has "
            f"mass ({listed}); expected 0 kg for each of {', '.join(REAR_MASSES)}"
        )
    zero = np.zeros(wm.human.n)
    pose = wm.human.body_placements(zero)
    parts: list[DevicePart] = []

    def add(name: str, body: str, mass: float, a: NDArray, b: NDArray) -> None:
        if mass == 0.0:
            return
        a_l = np.asarray(pose[body].actInv(a), float)
        b_l = np.asarray(pose[body].actInv(b), float)
        I = _rod(mass, a_l, b_l)
        parts.append(
            DevicePart(
                name,
                body,
                float(mass),
                0.5 * (a_l + b_l),
                np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]),
            )
        )

    mount = wm.mount
    for side, leg in wm.legs.items():
        sm = mount.sides[side]
        p = leg.points_ref_m
        add(f"exo_{side}_post", mount.base_body, P.m_b_kg, p["O"], p["O"])
        add(f"exo_{side}_bracket", mount.base_body, P.m1_kg, p["O"], p["A1"])
        add(f"exo_{side}_waist_link", mount.waist_body, P.m2_kg, p["A1"], p["A2"])
        add(f"exo_{side}_thigh_link", sm.thigh, P.m3_kg, p["A2"], p["A3"])
        add(f"exo_{side}_shank_link", sm.shank, P.m4_kg, p["A3"], p["A4"])
        add(f"exo_{side}_foot_link", sm.foot, P.m8_kg, p["A4"], p["toe"])
    if wm.load_kg > 0.0:
        point = pose[mount.load_body].act(np.asarray(mount.load_point_m, float))
        add("exo_load", mount.load_body, wm.load_kg, point, point)
    return parts


def _vec(values: Sequence[float] | NDArray[np.float64]) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, float).reshape(-1))


def wearer_osim_text(wm: WearerModel) -> str:
    """The wearer's ``.osim`` with the device's front chain and the load welded on.

    Raises:
        ExportError: the wearer's file is not an OpenSim 4 model (no ``BodySet``/``JointSet``
            under ``Model``), a part's name is taken, or the rear chain has mass.
    """
    path = Path(str(wm.human.path))
    tree = ET.parse(path)
    model = tree.getroot().find("Model")
    bodyset = model.find("BodySet/objects") if model is not None else None
    jointset = model.find("JointSet/objects") if model is not None else None
    if model is None or bodyset is None or jointset is None:
        raise ExportError(
            f"{path}: Model/BodySet/objects or Model/JointSet/objects not found: expected an "
            "OpenSim 4 model file (version 40000 or later)"
        )
    taken = {b.get("name") for b in bodyset} | {j.get("name") for j in jointset}
    for part in device_parts(wm):
        for name in (part.name, f"{part.name}_weld"):
            if name in taken:
                raise ExportError(
                    f"{path}: the model already has a component named {name!r}; the device's "
                    "parts need their own names"
                )
        body = ET.SubElement(bodyset, "Body", name=part.name)
        ET.SubElement(body, "mass").text = repr(part.mass_kg)
        ET.SubElement(body, "mass_center").text = _vec(part.com_m)
        ET.SubElement(body, "inertia").text = _vec(part.inertia_kgm2)
        weld = ET.SubElement(jointset, "WeldJoint", name=f"{part.name}_weld")
        ET.SubElement(weld, "socket_parent_frame").text = f"/bodyset/{part.body}"
        ET.SubElement(weld, "socket_child_frame").text = f"/bodyset/{part.name}"
    model.set("name", f"{model.get('name', 'model')}_with_exo")
    ET.indent(tree, space="\t")
    return ET.tostring(tree.getroot(), encoding="unicode", xml_declaration=True) + "\n"


def write_wearer_osim(wm: WearerModel, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write :func:`wearer_osim_text` to ``path`` (never over the wearer's own file)."""
    path = Path(path)
    src = Path(str(wm.human.path))
    if path.resolve() == src.resolve():
        raise ExportError(f"{path} is the wearer's model file; choose another file name")
    if path.exists() and not overwrite:
        raise ExportError(f"{path} exists; pass overwrite=True to replace it")
    text = wearer_osim_text(wm)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _load_bodies(loads: Sequence[Sequence[PointLoad]]) -> list[str]:
    """The body of each load column, the same at every frame."""
    if not loads:
        raise ExportError("no frames of ground loads to write")
    bodies = [ld.body for ld in loads[0]]
    for i, frame in enumerate(loads):
        got = [ld.body for ld in frame]
        if got != bodies:
            raise ExportError(
                f"frame {i}: the loads act on {got}, but frame 0's on {bodies}: every frame "
                "needs the same loads in the same order"
            )
    return bodies


def _prefixes(bodies: Sequence[str]) -> list[str]:
    return [f"{body}_{k}_" for k, body in enumerate(bodies)]


def grf_mot_text(
    time_s: NDArray[np.float64], loads: Sequence[Sequence[PointLoad]], name: str = "exo_grf"
) -> str:
    """The loads as an OpenSim GRF storage: per load ``<body>_<k>_force_v{x,y,z}``,
    ``…_force_p{x,y,z}`` and ``…_torque_{x,y,z}``, all in ground, full precision.

    Raises:
        ExportError: the frames disagree on the loads, or the times and frames differ in number.
    """
    time_s = np.asarray(time_s, float)
    bodies = _load_bodies(loads)
    if len(time_s) != len(loads):
        raise ExportError(f"{len(time_s)} times for {len(loads)} frames of ground loads")
    labels = ["time"]
    for pre in _prefixes(bodies):
        labels += [f"{pre}force_v{c}" for c in "xyz"]
        labels += [f"{pre}force_p{c}" for c in "xyz"]
        labels += [f"{pre}torque_{c}" for c in "xyz"]
    rows = []
    for t, frame in zip(time_s, loads, strict=True):
        row = [float(t)]
        for ld in frame:
            for x in (ld.force, ld.point, ld.torque):
                row += [float(v) for v in np.asarray(x, float)]
        if not np.all(np.isfinite(row)):
            raise ExportError(f"t = {t:.6f} s: non-finite ground load values: refusing to write")
        rows.append("\t".join(repr(v) for v in row))
    head = [name, "version=1", f"nRows={len(rows)}", f"nColumns={len(labels)}", "inDegrees=no"]
    return "\n".join([*head, "endheader", "\t".join(labels), *rows]) + "\n"


def external_loads_text(loads: Sequence[Sequence[PointLoad]], datafile: str) -> str:
    """The ``ExternalLoads`` document for :func:`grf_mot_text`'s columns (all in ground)."""
    bodies = _load_bodies(loads)
    doc = ET.Element("OpenSimDocument", Version="40000")
    el = ET.SubElement(doc, "ExternalLoads", name="exo_grf")
    objs = ET.SubElement(el, "objects")
    for body, pre in zip(bodies, _prefixes(bodies), strict=True):
        ef = ET.SubElement(objs, "ExternalForce", name=pre.rstrip("_"))
        for tag, text in (
            ("applied_to_body", body),
            ("force_expressed_in_body", "ground"),
            ("point_expressed_in_body", "ground"),
            ("force_identifier", f"{pre}force_v"),
            ("point_identifier", f"{pre}force_p"),
            ("torque_identifier", f"{pre}torque_"),
            ("data_source_name", "Unassigned"),
        ):
            ET.SubElement(ef, tag).text = text
    ET.SubElement(el, "groups")
    ET.SubElement(el, "datafile").text = datafile
    ET.indent(doc, space="\t")
    return ET.tostring(doc, encoding="unicode", xml_declaration=True) + "\n"


def write_external_loads(
    xml_path: str | Path,
    time_s: NDArray[np.float64],
    loads: Sequence[Sequence[PointLoad]],
    *,
    overwrite: bool = False,
) -> tuple[Path, Path]:
    """Write the loads as ``<xml_path stem>.mot`` beside ``xml_path`` and the ``.xml`` naming it.

    Returns:
        ``(xml_path, mot_path)``.

    Raises:
        ExportError: a file exists and ``overwrite`` is false, or the loads are inconsistent.
    """
    xml_path = Path(xml_path)
    mot_path = xml_path.with_suffix(".mot")
    for p in (xml_path, mot_path):
        if p.exists() and not overwrite:
            raise ExportError(f"{p} exists; pass overwrite=True to replace it")
    mot = grf_mot_text(time_s, loads, mot_path.stem)
    xml = external_loads_text(loads, mot_path.name)
    xml_path.parent.mkdir(parents=True, exist_ok=True)
    mot_path.write_text(mot)
    xml_path.write_text(xml)
    return xml_path, mot_path
