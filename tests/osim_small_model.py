"""A small OpenSim model with every joint and function type exo-pin reads (for the tests).

Free → Ball → Universal → CustomJoint → Weld and Free → Slider → Pin; the CustomJoint has
non-orthogonal axes, a NaturalCubicSpline inside a MultiplierFunction, a cubic
PolynomialFunction, a PiecewiseLinearFunction, a SimmSpline and a non-zero Constant; a
CoordinateCouplerConstraint couples slide_q to pin_q. Offset frames on both sides of each joint.
"""

from __future__ import annotations

SMALL = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<Model name="small">
<gravity>0.3 -9.81 0.2</gravity>
<BodySet><objects>
{bodies}
</objects></BodySet>
<JointSet><objects>
{joints}
</objects></JointSet>
<ConstraintSet><objects>
<CoordinateCouplerConstraint name="couple">
  <isEnforced>true</isEnforced>
  <coupled_coordinates_function><LinearFunction><coefficients>0.5 0.1</coefficients>
  </LinearFunction></coupled_coordinates_function>
  <independent_coordinate_names>pin_q</independent_coordinate_names>
  <dependent_coordinate_name>slide_q</dependent_coordinate_name>
  <scale_factor>1</scale_factor>
</CoordinateCouplerConstraint>
</objects></ConstraintSet>
</Model>
</OpenSimDocument>
"""


def _body(name: str, k: int) -> str:
    m, c = 1.0 + k, (0.05 * k, -0.1, 0.02 * k)
    inertia = (0.1 + 0.01 * k, 0.12, 0.09 + 0.02 * k, 0.003 * k, -0.002, 0.001 * k)
    return (
        f'<Body name="{name}"><mass>{m}</mass><mass_center>{" ".join(map(str, c))}'
        f'</mass_center><inertia>{" ".join(map(str, inertia))}</inertia></Body>'
    )


def _frame(name: str, parent: str, t: str, o: str) -> str:
    return (
        f'<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent>'
        f"<translation>{t}</translation><orientation>{o}</orientation>"
        "</PhysicalOffsetFrame>"
    )


def _joint(
    kind: str, name: str, parent: str, child: str, coords: list[str], extra: str = ""
) -> str:
    cs = "".join(
        f'<Coordinate name="{c}"><range>-2 2</range><default_value>0.1</default_value></Coordinate>'
        for c in coords
    )
    frames = _frame(f"{name}_p", parent, "0.1 -0.2 0.05", "0.2 -0.1 0.3") + _frame(
        f"{name}_c", f"/bodyset/{child}", "-0.03 0.15 0.01", "-0.1 0.25 0.05"
    )
    return (
        f'<{kind} name="{name}"><socket_parent_frame>{name}_p</socket_parent_frame>'
        f"<socket_child_frame>{name}_c</socket_child_frame><coordinates>{cs}</coordinates>"
        f"<frames>{frames}</frames>{extra}</{kind}>"
    )


def _axis(name: str, coord: str, axis: str, fn: str) -> str:
    return (
        f'<TransformAxis name="{name}"><coordinates>{coord}</coordinates><axis>{axis}</axis>'
        f"{fn}</TransformAxis>"
    )


SPATIAL = "<SpatialTransform>{}</SpatialTransform>".format(
    _axis(
        "rotation1",
        "cj_a",
        "0 0 1",
        '<LinearFunction name="function"><coefficients>1 0' "</coefficients></LinearFunction>",
    )
    + _axis(
        "rotation2",
        "cj_a",
        "1 0.3 0",
        '<MultiplierFunction name="function"><function>'
        "<NaturalCubicSpline><x>-2 -1 0 1 2</x><y>0.1 -0.2 0.05 0.3 0.0</y>"
        "</NaturalCubicSpline></function><scale>1.3</scale></MultiplierFunction>",
    )
    + _axis(
        "rotation3",
        "cj_b",
        "0.2 1 0.1",
        '<PolynomialFunction name="function">'
        "<coefficients>0.1 -0.3 0.8 0.05</coefficients></PolynomialFunction>",
    )
    + _axis(
        "translation1",
        "cj_b",
        "1 0 0",
        '<PiecewiseLinearFunction name="function">'
        "<x>-2 -0.5 0.5 2</x><y>0 0.02 -0.01 0.03</y></PiecewiseLinearFunction>",
    )
    + _axis(
        "translation2", "", "0 1 0.2", '<Constant name="function"><value>0.04</value>' "</Constant>"
    )
    + _axis(
        "translation3",
        "cj_a",
        "0 0 1",
        '<SimmSpline name="function"><x>-2 0 2</x>' "<y>0.01 0.03 -0.02</y></SimmSpline>",
    )
)


def small_model_text() -> str:
    names = ["b_free", "b_ball", "b_univ", "b_slide", "b_pin", "b_custom", "b_weld"]
    bodies = "\n".join(_body(n, k) for k, n in enumerate(names))
    joints = "\n".join(
        [
            _joint(
                "FreeJoint",
                "free",
                "/ground",
                "b_free",
                ["fr_x", "fr_y", "fr_z", "fr_tx", "fr_ty", "fr_tz"],
            ),
            _joint("BallJoint", "ball", "/bodyset/b_free", "b_ball", ["ba_x", "ba_y", "ba_z"]),
            _joint("UniversalJoint", "univ", "/bodyset/b_ball", "b_univ", ["un_x", "un_y"]),
            _joint("SliderJoint", "slide", "/bodyset/b_free", "b_slide", ["slide_q"]),
            _joint("PinJoint", "pin", "/bodyset/b_slide", "b_pin", ["pin_q"]),
            _joint(
                "CustomJoint", "custom", "/bodyset/b_univ", "b_custom", ["cj_a", "cj_b"], SPATIAL
            ),
            _joint("WeldJoint", "weld", "/bodyset/b_custom", "b_weld", []),
        ]
    )
    return SMALL.format(bodies=bodies, joints=joints)
