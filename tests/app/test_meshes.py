"""Meshes of the 3-D view: trimesh extrusions (concave too), the robot body, a user's mesh file."""

import numpy as np
import pytest
import trimesh

from workbench.app.meshes import (
    CIRCLE_SECTIONS,
    ROBOT_BODY_HEIGHT_M,
    WALL_HEIGHT_M,
    WALL_THICKNESS_M,
    load_robot_mesh,
    obstacle_mesh,
    robot_body,
    seen_from_above,
)
from workbench.app.robot_mesh import with_robot_mesh
from workbench.scenes import SceneError, load_scene, parse_scene, save_scene
from workbench.sim.world import Box, Circle, Polygon, Polyline


def solid(mesh) -> trimesh.Trimesh:
    vertices, faces = mesh
    assert vertices.dtype == np.float32 and faces.dtype == np.uint32
    return trimesh.Trimesh(vertices, faces, process=False)


def shoelace(points) -> float:
    x, y = np.asarray(points, float).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize(
    "points",
    [
        [(2, 2), (1, 0.5), (0, 2), (0, 0), (2, 0)],  # a notch: a fan from vertex 0 fills it
        [(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)],  # an L
        [(0, 0), (0, 2), (2, 2), (2, 0)],  # clockwise square
    ],
)
def test_polygons_concave_or_not_extrude_to_their_exact_solid(points):
    mesh = solid(obstacle_mesh(Polygon(tuple(points))))
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(shoelace(points) * WALL_HEIGHT_M, rel=1e-6)  # float32
    assert mesh.bounds[:, 2] == pytest.approx([0.0, WALL_HEIGHT_M])


def test_boxes_circles_and_walls_have_their_volumes():
    box = solid(obstacle_mesh(Box((1.0, 2.0), (0.6, 0.4), 0.3)))
    assert box.volume == pytest.approx(0.6 * 0.4 * WALL_HEIGHT_M)
    circle = solid(obstacle_mesh(Circle((0.0, 0.0), 0.5)))
    # A regular n-gon inscribed in the circle: (n / 2) r^2 sin(2 pi / n).
    n = CIRCLE_SECTIONS
    assert circle.volume == pytest.approx(n / 2 * 0.25 * np.sin(2 * np.pi / n) * WALL_HEIGHT_M)
    walls = solid(obstacle_mesh(Polyline(((0, 0), (2, 0), (2, 3)))))
    assert walls.volume == pytest.approx(
        (2 + 3) * WALL_THICKNESS_M * WALL_HEIGHT_M, rel=0.01
    )  # the two walls overlap at the corner by a thickness squared


def test_the_robot_body_is_a_cylinder_on_two_wheels_within_its_radius():
    radius = 0.3
    body = solid(robot_body(radius))
    lo, hi = body.bounds
    assert hi[2] == pytest.approx(ROBOT_BODY_HEIGHT_M) and lo[2] == pytest.approx(0.0)
    assert np.all(np.abs(body.vertices[:, :2]).max(axis=0) <= radius + 1e-6)
    assert body.body_count == 3


def test_a_users_mesh_file_is_loaded_as_it_is(tmp_path):
    box = trimesh.creation.box(extents=(0.5, 0.4, 0.3))
    path = tmp_path / "robot.stl"
    box.export(path)
    vertices, faces = load_robot_mesh(path)
    assert len(faces) == len(box.faces)
    assert np.ptp(vertices, axis=0) == pytest.approx([0.5, 0.4, 0.3], abs=1e-6)


@pytest.mark.parametrize("case", ["missing", "garbage", "millimetres"])
def test_a_bad_mesh_file_is_a_one_line_error_naming_it(tmp_path, case):
    path = tmp_path / "robot.stl"
    if case == "garbage":
        path.write_bytes(b"solid nonsense\nthis is not an stl\n")
    elif case == "millimetres":
        trimesh.creation.box(extents=(500.0, 400.0, 300.0)).export(path)
    with pytest.raises(ValueError) as info:
        load_robot_mesh(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_scenes_name_a_robot_mesh_relative_to_their_file(tmp_path):
    trimesh.creation.box(extents=(0.5, 0.4, 0.3)).export(tmp_path / "robot.obj")
    scene = with_robot_mesh(load_scene("u_trap"), tmp_path / "robot.obj")
    saved = save_scene(scene, tmp_path / "mine.toml")
    again = load_scene(saved)
    assert again.robot_mesh == str((tmp_path / "robot.obj").resolve())
    data = {"name": "x", "description": "d", "start": {"x_m": 0, "y_m": 0}, "goals": [[1, 1]]}
    relative = parse_scene(data | {"robot_mesh": "robot.obj"}, base_dir=tmp_path)
    assert relative.robot_mesh == str(tmp_path / "robot.obj")
    with pytest.raises(SceneError, match="robot_mesh"):
        parse_scene(data | {"robot_mesh": "nope.stl"}, base_dir=tmp_path)


def test_the_workbench_draws_the_users_robot(tmp_path):
    from workbench.app.server import Workbench

    box = trimesh.creation.box(extents=(0.5, 0.4, 0.3))
    box.export(tmp_path / "robot.stl")
    wb = Workbench(with_robot_mesh(load_scene("u_trap"), tmp_path / "robot.stl"), port=0)
    try:
        assert np.ptp(wb.layers.robot.vertices, axis=0) == pytest.approx([0.5, 0.4, 0.3])
    finally:
        wb.stop()
    plain = Workbench("u_trap", port=0)
    try:
        assert len(plain.layers.robot.vertices) == len(robot_body(0.25)[0])
    finally:
        plain.stop()


@pytest.mark.parametrize(
    "obstacle",
    [
        Box((1.0, 2.0), (0.6, 0.4), 0.3),
        Circle((0.0, 0.0), 0.5),
        Polyline(((0, 0), (2, 0), (2, 3))),
        Polygon(((0, 0), (2, 0), (2, 2), (1, 0.5), (0, 2))),
    ],
)
def test_drawn_obstacles_lose_only_their_floor(obstacle):
    """What the view draws: every face of the solid but the ones on the ground facing down, and
    the top still covers the footprint (seen from above, nothing is missing)."""
    full = solid(obstacle_mesh(obstacle))
    drawn = solid(seen_from_above(obstacle_mesh(obstacle)))
    down = (full.face_normals[:, 2] < -0.99) & (full.triangles_center[:, 2] < 1e-6)
    assert down.any()
    assert len(drawn.faces) == len(full.faces) - down.sum()
    assert not ((drawn.face_normals[:, 2] < -0.99) & (drawn.triangles_center[:, 2] < 1e-6)).any()
    up = drawn.face_normals[:, 2] > 0.99
    assert drawn.area_faces[up].sum() == pytest.approx(full.area_faces[down].sum(), rel=1e-5)
