"""Triangle meshes for the 3-D view (Z up), built with trimesh.

Obstacles are their 2-D shapes extruded (``trimesh.creation.extrude_polygon``: a constrained
triangulation of the outline, so concave polygons render as the solids they are); walls are thin
extruded rectangles; the robot is a body cylinder with two wheels (trimesh primitives, joined by
``trimesh.util.concatenate``) unless the user gives a mesh file of the real robot
(:func:`load_robot_mesh`: STL, OBJ, PLY, GLB, OFF, ...).

Each obstacle mesh is built relative to the obstacle's reference point
(:func:`obstacle_reference`), so a drag only moves the node; the geometry is sent once.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
import trimesh

from workbench.app.session import obstacle_reference
from workbench.sim.world import Box, Circle, OccupancyGrid, Polygon, Polyline, Segment

WALL_HEIGHT_M = 0.35
WALL_THICKNESS_M = 0.06
CIRCLE_SECTIONS = 16
"""Facets around a round obstacle (from above, at the workbench's zooms, 16 look round; each
facet is triangles a software renderer draws every frame)."""
ROBOT_BODY_HEIGHT_M = 0.25
"""Height of the drawn robot body (the planner only knows its radius)."""
WHEEL_RADIUS_FRACTION = 0.35
"""Wheel radius as a share of the robot radius (a Pioneer: 0.095 of 0.25 m)."""
WHEEL_WIDTH_M = 0.05
ROBOT_MESH_MAX_EXTENT_M = 20.0
"""A robot mesh larger than this across is refused: it is almost surely in millimetres."""

Mesh = tuple[np.ndarray, np.ndarray]
"""(V, 3) float32 vertices in metres and (F, 3) uint32 triangle indices."""


def _arrays(mesh: trimesh.Trimesh) -> Mesh:
    return (
        np.ascontiguousarray(mesh.vertices, dtype=np.float32),
        np.ascontiguousarray(mesh.faces, dtype=np.uint32),
    )


def _extrude(outline, height: float) -> trimesh.Trimesh:
    polygon = shapely.Polygon(np.asarray(outline, dtype=float))
    if not polygon.is_valid:  # a self-touching outline: extrude its repaired area
        polygon = shapely.make_valid(polygon)
        parts = getattr(polygon, "geoms", [polygon])
        polygons = [g for g in parts if isinstance(g, shapely.Polygon) and g.area > 0]
        return trimesh.util.concatenate(
            [trimesh.creation.extrude_polygon(g, height) for g in polygons]
        )
    return trimesh.creation.extrude_polygon(polygon, height)


def prism(outline: np.ndarray, height: float) -> Mesh:
    """An outline (K, 2), convex or not, extruded from z = 0 to ``height``."""
    return _arrays(_extrude(outline, height))


def _wall_outline(a, b, thickness: float) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = np.array([-d[1], d[0]]) / max(np.hypot(*d), 1e-9) * thickness / 2
    return np.array([a - n, b - n, b + n, a + n])


def _walls(segments: np.ndarray) -> Mesh:
    return _arrays(
        trimesh.util.concatenate(
            [
                _extrude(_wall_outline(s[:2], s[2:], WALL_THICKNESS_M), WALL_HEIGHT_M)
                for s in segments
            ]
        )
    )


def obstacle_mesh(obstacle) -> Mesh | None:
    """(vertices, faces) relative to the obstacle's reference point; None for grid worlds
    (they are drawn as an image, see :func:`grid_image`)."""
    ref = np.asarray(obstacle_reference(obstacle))
    if isinstance(obstacle, Circle):
        body = trimesh.creation.cylinder(
            radius=obstacle.radius_m, height=WALL_HEIGHT_M, sections=CIRCLE_SECTIONS
        )
        body.apply_translation((0.0, 0.0, WALL_HEIGHT_M / 2))
        return _arrays(body)
    if isinstance(obstacle, Box):
        return prism(obstacle.corners() - ref, WALL_HEIGHT_M)
    if isinstance(obstacle, Polygon):
        return prism(np.asarray(obstacle.points, float) - ref, WALL_HEIGHT_M)
    if isinstance(obstacle, Segment | Polyline):
        return _walls(obstacle.segments() - np.tile(ref, 2))
    if isinstance(obstacle, OccupancyGrid):
        return None
    raise ValueError(f"no mesh for obstacle type {type(obstacle).__name__}")


def seen_from_above(mesh: Mesh) -> Mesh:
    """``mesh`` without its faces on the ground that face down (an obstacle's floor): the
    camera looks down on the world and never sees them, and a software renderer still pays for
    each. The vertices stay as they are; only faces go."""
    vertices, faces = mesh
    tri = vertices[faces]  # (F, 3, 3)
    normal_z = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2]
    on_ground = np.all(np.abs(tri[:, :, 2]) < 1e-6, axis=1)
    return vertices, np.ascontiguousarray(faces[~(on_ground & (normal_z < 0))])


def robot_body(radius_m: float) -> Mesh:
    """A round differential-drive robot of ``radius_m`` in its own frame (x forward, z up): a
    body cylinder on two wheels at its sides, the wheels' axle through the centre."""
    wheel_r = WHEEL_RADIUS_FRACTION * radius_m
    body = trimesh.creation.cylinder(
        radius=radius_m, height=ROBOT_BODY_HEIGHT_M - wheel_r, sections=32
    )
    body.apply_translation((0.0, 0.0, wheel_r + (ROBOT_BODY_HEIGHT_M - wheel_r) / 2))
    parts = [body]
    for side in (-1.0, 1.0):
        wheel = trimesh.creation.cylinder(radius=wheel_r, height=WHEEL_WIDTH_M, sections=20)
        wheel.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
        wheel.apply_translation((0.0, side * (radius_m - WHEEL_WIDTH_M / 2), wheel_r))
        parts.append(wheel)
    return _arrays(trimesh.util.concatenate(parts))


def load_robot_mesh(path: str | Path) -> Mesh:
    """The user's robot model from a mesh file (any format trimesh reads without extras: STL,
    OBJ, PLY, OFF, GLB/GLTF), in metres, x forward, z up, origin at the robot centre (the point
    the planner's pose is of). Scenes and GLB files are flattened into one mesh.

    Raises ``ValueError`` (one line, naming the file) when it is missing, unreadable, empty,
    not finite or larger than :data:`ROBOT_MESH_MAX_EXTENT_M` (millimetres, most likely).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"robot mesh {path}: no such file")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many kinds for a bad file
        raise ValueError(
            f"robot mesh {path}: cannot read it ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"robot mesh {path}: no triangles in it")
    vertices, faces = _arrays(mesh)
    if not np.all(np.isfinite(vertices)):
        raise ValueError(f"robot mesh {path}: vertices are not all finite")
    extent = float(np.ptp(vertices, axis=0).max())
    if extent > ROBOT_MESH_MAX_EXTENT_M:
        raise ValueError(
            f"robot mesh {path}: {extent:g} across; give it in metres "
            f"(at most {ROBOT_MESH_MAX_EXTENT_M:g} m)"
        )
    return vertices, faces


GRID_IMAGE_MAX_PX = 1024
"""Longest side of a grid's ground image; bigger maps are pooled (a cell block shows occupied
if any of its cells is) so a building-sized map stays a texture the browser draws smoothly."""


def grid_image(obstacle: OccupancyGrid) -> np.ndarray:
    """(ny', nx', 3) uint8: occupied cells dark, free cells light grey, cells the map calls
    unknown (``obstacle.unknown``, free for the simulator) a mid blue-grey. Grids longer than
    :data:`GRID_IMAGE_MAX_PX` are pooled by a whole factor (the caller scales the image to the
    grid's size in metres, so only the texture gets coarser)."""
    occupied = obstacle.occupied
    unknown = getattr(obstacle, "unknown", None)
    factor = -(-max(occupied.shape) // GRID_IMAGE_MAX_PX)
    if factor > 1:
        occupied = _pool_any(occupied, factor)
        unknown = _pool_any(unknown, factor) & ~occupied if unknown is not None else None
    img = np.full((*occupied.shape, 3), 235, dtype=np.uint8)
    if unknown is not None:
        img[unknown] = (175, 182, 195)
    img[occupied] = (70, 70, 80)
    return img


def _pool_any(mask: np.ndarray, factor: int) -> np.ndarray:
    """(ceil(ny / f), ceil(nx / f)) bool: any cell of each f x f block."""
    ny, nx = mask.shape
    pad = np.pad(mask, ((0, -ny % factor), (0, -nx % factor)))
    return pad.reshape(pad.shape[0] // factor, factor, pad.shape[1] // factor, factor).any(
        axis=(1, 3)
    )


def disk_outline(radius: float, n: int = 20) -> np.ndarray:
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])
