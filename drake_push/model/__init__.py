"""The pure pushing model (SPEC sections 2-3): numpy only, no Drake systems."""

from drake_push.model.dynamics import body_to_world, rollout, rotation, step, world_to_body
from drake_push.model.friction_cone import cone_edges, friction_cone_matrix
from drake_push.model.grasp import grasp_block_derivatives, grasp_blocks, grasp_matrix
from drake_push.model.limit_surface import GRAVITY, LimitSurface
from drake_push.model.polygon import Polygon, rectangle
from drake_push.model.shape_factory import SHAPES, make_shape
from drake_push.model.shapes import ContactGeometry, Ellipse, Shape, SmoothShape

__all__ = [
    "GRAVITY",
    "SHAPES",
    "ContactGeometry",
    "Ellipse",
    "LimitSurface",
    "Polygon",
    "Shape",
    "SmoothShape",
    "body_to_world",
    "cone_edges",
    "friction_cone_matrix",
    "grasp_block_derivatives",
    "grasp_blocks",
    "grasp_matrix",
    "make_shape",
    "rectangle",
    "rollout",
    "rotation",
    "step",
    "world_to_body",
]
