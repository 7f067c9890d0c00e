"""Scenes built from numpy arrays (Scene(), add_mesh, add_material, add_instance): what
the Blender add-on builds its scene with, and the checks on what comes in."""

import numpy as np
import pytest

import toonkit

SMALL = dict(width=96, height=72)
STYLE = {"shader": {"plugin": "toon"}, "edges": [{"plugin": "silhouette"}, {"plugin": "crease"}]}


def rebuilt(source):
    """`source` made again from its arrays alone, every part through the add_* calls."""
    scene = toonkit.Scene()
    for mesh in source.meshes:
        uvs = mesh.uvs if len(mesh.uvs) else None
        scene.add_mesh(mesh.positions, mesh.indices, normals=mesh.normals, uvs=uvs, name=mesh.name)
    for mat in source.materials:
        scene.add_material(mat.name, mat.base_color, mat.base_color_texture, mat.double_sided, mat.specular_color)
    for inst in source.instances:
        scene.add_instance(inst.mesh, inst.material, inst.object_to_world, inst.name, inst.object_id)
    cam = source.cameras[0]
    added = scene.add_camera(cam.name, (0, 0, 1), (0, 0, 0), yfov=cam.yfov)
    added.camera_to_world = cam.camera_to_world
    for light in source.lights:
        scene.add_light(light.type, light.direction, light.position, light.color, light.intensity, light.name)
    return scene


def test01_a_rebuilt_teapot_renders_the_same_bits(teapot):
    scene = rebuilt(teapot)
    assert scene.source == "<python>"
    assert scene.triangle_count == teapot.triangle_count
    a = toonkit.render(teapot, STYLE, aovs=True, **SMALL)
    b = toonkit.render(scene, STYLE, aovs=True, **SMALL)
    assert np.array_equal(a.image, b.image)
    for name in ("Z", "N.X", "id.object", "edges.0_silhouette", "edges.1_crease"):
        assert np.array_equal(a.aov(name), b.aov(name)), name


def test02_any_integer_index_dtype_and_flat_indices():
    scene = toonkit.Scene()
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    for dtype in (np.int32, np.int64, np.uint32, np.uint16):
        k = scene.add_mesh(pos, np.array([0, 1, 2], dtype=dtype))
        assert scene.meshes[k].indices.tolist() == [[0, 1, 2]]
        assert scene.meshes[k].indices.dtype == np.uint32
    # no normals given: computed (the triangle faces +Z)
    assert np.allclose(scene.meshes[0].normals, [[0, 0, 1]] * 3)


def test03_per_triangle_materials_and_instances():
    scene = toonkit.Scene()
    red = scene.add_material("red", (1, 0, 0))
    blue = scene.add_material("blue", (0, 0, 1, 1))
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float32)
    mesh = scene.add_mesh(quad, [[0, 1, 2], [0, 2, 3]], triangle_materials=[red, blue])
    first = scene.add_instance(mesh, red)
    shifted = np.eye(4)
    shifted[0, 3] = 3.0
    second = scene.add_instance(mesh, red, shifted, name="second", object_id=7)
    assert [i.object_id for i in scene.instances] == [first + 1, 7]
    assert scene.instances[second].name == "second"
    assert np.allclose(scene.instances[second].object_to_world, shifted)
    scene.add_camera("cam", (1.5, 0, 6), (1.5, 0, 0))
    frame = toonkit.render(scene, {"shader": {"plugin": "flat"}, "edges": []}, aovs=["id"], **SMALL)
    ids = set(np.unique(frame.aov("id.material")).tolist())
    assert ids == {0.0, red + 1.0, blue + 1.0}


def test04_bad_input_is_refused_with_a_message():
    scene = toonkit.Scene()
    pos = np.zeros((3, 3), dtype=np.float32)
    with pytest.raises(ValueError, match=r"add_mesh: positions: expected an array of numbers of shape \(N, 3\)"):
        scene.add_mesh(np.zeros((3, 2)), [0, 1, 2])
    with pytest.raises(ValueError, match=r"add_mesh: indices\[1\]: vertex 3 is not in 0..3 - 1"):
        scene.add_mesh(pos, [0, 1, 2, 0, 1, 3])
    with pytest.raises(ValueError, match=r"add_mesh: indices: expected integers"):
        scene.add_mesh(pos, np.array([0.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match=r"add_mesh: indices: expected an integer array of shape \(T, 3\) or \(3T,\)"):
        scene.add_mesh(pos, [0, 1])
    with pytest.raises(ValueError, match=r"add_mesh: normals \(one per position\)"):
        scene.add_mesh(pos, [0, 1, 2], normals=np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"add_mesh: triangle_materials\[0\]: material 0 is not in the scene"):
        scene.add_mesh(pos, [0, 1, 2], triangle_materials=[0])
    with pytest.raises(ValueError, match=r"add_material: base_color: expected components in \[0, 1\]"):
        scene.add_material("m", (2, 0, 0))
    with pytest.raises(ValueError, match=r"add_material: base_color_texture: expected -1 \(none\) or an index below 0"):
        scene.add_material("m", base_color_texture=0)
    with pytest.raises(ValueError, match=r"add_instance: mesh: index 0 out of range \(0 meshes\)"):
        scene.add_instance(0)
    scene.add_mesh(pos, [0, 1, 2])
    with pytest.raises(ValueError, match=r"add_instance: material: index 0 out of range \(0 materials\)"):
        scene.add_instance(0)
    scene.add_material()
    with pytest.raises(ValueError, match=r"add_instance: object_to_world: the matrix is singular"):
        scene.add_instance(0, 0, np.zeros((4, 4)))
    assert scene.meshes and not scene.instances


def test05_a_scene_without_instances_is_not_renderable():
    scene = toonkit.Scene()
    scene.add_camera("cam", (0, 0, 5), (0, 0, 0))
    with pytest.raises(toonkit.Error, match="<python>"):
        toonkit.render(scene, STYLE, **SMALL)
