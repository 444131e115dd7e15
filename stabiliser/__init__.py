"""Balance of a humanoid in double support (the lowest layer: imports neither :mod:`ik` nor
:mod:`retarget`).

The support polygon (:mod:`stabiliser.support`), the zero-moment point and the ground wrench
(:mod:`stabiliser.zmp`), the contact wrench cone of two soles (:mod:`stabiliser.wrench_cone`), the
LIPM stabiliser (:mod:`stabiliser.lipm`), the CoM plan over a contact schedule by ZMP preview control
(:mod:`stabiliser.zmp_preview`) and the toolkit's base errors (:mod:`stabiliser.errors`).
"""

from stabiliser.errors import OptionError, RetargetError
from stabiliser.lipm import LipmController, LipmGains, LipmStep
from stabiliser.support import convex_hull, halfplanes, polygon_centre, signed_distance, support_polygon
from stabiliser.wrench_cone import cone_faces, feet_wrench_cone, normalised_violation, sole_generators
from stabiliser.zmp import (
    GRAVITY,
    LinearisedWrench,
    contact_wrench,
    friction_rows,
    halfplane_rows,
    linearised_wrench,
    lipm_zmp,
    multibody_zmp,
    zmp_from_wrench,
)
from stabiliser.zmp_preview import PreviewGains, PreviewResult, preview_com, preview_gains, zmp_reference

__all__ = [
    "GRAVITY",
    "LinearisedWrench",
    "LipmController",
    "LipmGains",
    "LipmStep",
    "OptionError",
    "PreviewGains",
    "PreviewResult",
    "RetargetError",
    "cone_faces",
    "contact_wrench",
    "convex_hull",
    "feet_wrench_cone",
    "friction_rows",
    "halfplane_rows",
    "halfplanes",
    "linearised_wrench",
    "lipm_zmp",
    "multibody_zmp",
    "normalised_violation",
    "polygon_centre",
    "preview_com",
    "preview_gains",
    "signed_distance",
    "sole_generators",
    "support_polygon",
    "zmp_from_wrench",
    "zmp_reference",
]
