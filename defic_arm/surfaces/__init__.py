"""Surfaces the tool presses on, each behind one contract (:class:`~defic_arm.surfaces.base.Surface`).

==============  =================================================================  =======================
kind            the surface                                                        signed distance
==============  =================================================================  =======================
``plane``       :class:`Plane`: point, outward normal                              ``n . (p - p0)``
``sphere``      :class:`Sphere`: the outside of a ball                             ``|p - c| - R``
``cylinder``    :class:`Cylinder`: the outside of a cylinder's curved face         radial distance ``- R``
``box``         :class:`Box`: the outside of a box, turned and placed anywhere     exact box distance
``mesh``        :class:`Mesh`: a triangle mesh or height field (coal's queries)    to the nearest triangle
==============  =================================================================  =======================
"""

from __future__ import annotations

from typing import Any

from defic_arm.errors import ConfigError, suggest
from defic_arm.surfaces.base import Surface
from defic_arm.surfaces.box import Box
from defic_arm.surfaces.cylinder import Cylinder
from defic_arm.surfaces.mesh import Mesh, height_field
from defic_arm.surfaces.plane import Plane
from defic_arm.surfaces.sphere import Sphere

#: Every surface kind by name.
SURFACES: dict[str, type[Surface]] = {cls.kind: cls for cls in (Plane, Sphere, Cylinder, Box, Mesh)}


def surface_from_description(description: dict[str, Any]) -> Surface:
    """Rebuild a surface from :meth:`Surface.describe`'s plain data (what a saved trajectory carries).

    Raises:
        ConfigError: An unknown kind, or a description that does not build.
    """
    if not isinstance(description, dict) or "kind" not in description:
        raise ConfigError(f"a surface description is a table with a 'kind', got {description!r}")
    params = dict(description)
    kind = params.pop("kind")
    if kind not in SURFACES:
        raise ConfigError(f"unknown surface kind {kind!r}{suggest(str(kind), SURFACES)}; valid: {', '.join(SURFACES)}")
    if kind == "mesh":
        up = params.pop("up", None)
        smooth = bool(params.pop("smooth", False))
        if "file" in params:
            mesh = Mesh.from_file(
                params["file"],
                scale=params.get("scale", 1.0),
                position=params.get("position"),
                rpy=params.get("rpy"),
                up=up,
            )
            return mesh.smoothed() if smooth else mesh
        if "vertices" not in params or "triangles" not in params:
            raise ConfigError(f"a mesh description needs a 'file' or 'vertices' and 'triangles', got {description!r}")
        return Mesh(params["vertices"], params["triangles"], up=up)
    try:
        return SURFACES[kind](**params)
    except TypeError as err:
        raise ConfigError(f"surface description {description!r} does not fit a {kind}: {err}") from err


__all__ = [
    "SURFACES",
    "Box",
    "Cylinder",
    "Mesh",
    "Plane",
    "Sphere",
    "Surface",
    "height_field",
    "surface_from_description",
]
