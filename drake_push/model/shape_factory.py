"""The object's :class:`~drake_push.model.shapes.Shape` from its configuration.

``object.shape`` (SPEC 2, ``drake_push.scenario.ObjectConfig``) selects the outline:

- ``ellipse``: semi-axes ``semi_axis_a`` (B-x) and ``semi_axis_b`` (B-y) [m];
- ``rectangle``: ``size: [length, width]`` [m] along B-x and B-y;
- ``polygon``: ``vertices: [[x, y], ...]`` [m], convex and counter-clockwise, re-centred
  on the footprint's area centroid (:attr:`~drake_push.model.polygon.Polygon.shift`);

with ``corner_radius`` [m] rounding a rectangle's or polygon's corners inside the given
outline (0: sharp).
"""

from __future__ import annotations

from drake_push.errors import ConfigError
from drake_push.model.polygon import Polygon, ShapeError, rectangle
from drake_push.model.shapes import Ellipse, Shape

SHAPES = ("ellipse", "rectangle", "polygon")  # object.shape


def make_shape(obj) -> Shape:
    """The shape of an ``ObjectConfig`` (any object with its fields).

    Raises:
        ConfigError: naming ``object.shape``, ``object.size``, ``object.vertices`` or
            ``object.corner_radius`` and the allowed range.
    """
    kind = obj.shape
    if kind not in SHAPES:
        raise ConfigError("object.shape", f"must be one of {', '.join(SHAPES)}, got '{kind}'")
    if kind == "ellipse":
        for name in ("semi_axis_a", "semi_axis_b"):
            value = getattr(obj, name)
            if not (isinstance(value, int | float) and value > 0 and value < float("inf")):
                raise ConfigError(f"object.{name}", f"must be > 0 m, got {value}")
        return Ellipse(obj.semi_axis_a, obj.semi_axis_b)
    try:
        if kind == "rectangle":
            if len(obj.size) != 2:
                raise ShapeError("size", f"must be [length, width] in m, got {obj.size}")
            return rectangle(float(obj.size[0]), float(obj.size[1]), obj.corner_radius)
        return Polygon(obj.vertices, obj.corner_radius)
    except ShapeError as error:
        raise ConfigError(f"object.{error.field}", str(error).split(": ", 1)[1]) from None


def describe_shape(obj) -> str:
    """A short label of an ``ObjectConfig``'s outline for tables: ``0.5 x 0.2 ellipse``
    (semi-axes), ``0.6 x 0.4 rectangle`` (sides), ``6-gon`` [m]; ``, rc 0.01`` when rounded."""
    if obj.shape == "ellipse":
        return f"{obj.semi_axis_a:g} x {obj.semi_axis_b:g} ellipse"
    text = (
        f"{obj.size[0]:g} x {obj.size[1]:g} rectangle"
        if obj.shape == "rectangle"
        else f"{len(obj.vertices)}-gon"
    )
    return text + (f", rc {obj.corner_radius:g}" if obj.corner_radius > 0 else "")
