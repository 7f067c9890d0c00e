// toonkit/loaders.h: scenes from files and the built-in ones.
//
// Every loader throws toonkit::Error with the file and the place in it
// ("dragon.ply: line 12: expected 3 coordinates"). Bare meshes (PLY, OBJ, STL)
// get Scene::framing_camera() and Scene::default_light().
#pragma once

#include "toonkit/scene.h"

#include <string>

namespace toonkit {

// How a bare mesh file (PLY, OBJ, STL) is placed: which of its axes is up
// (toonkit's, as glTF's, is +Y; Blender exports PLY and STL, and OBJ when
// told, with +Z up) and a uniform scale, both as the instance's transform,
// so the framing camera follows. A glTF scene has its own frame: asking it
// for another up axis or a scale is an error.
struct MeshPlacement {
    enum class Up { Y, Z };
    Up up = Up::Y;
    float scale = 1.0f;
};
// "y" or "z"; throws toonkit::Error naming `place` otherwise.
MeshPlacement::Up parse_up_axis(const std::string& name, const std::string& place);

// Dispatches on the extension: .gltf .glb .ply .obj .stl (case-insensitive).
Scene load_scene(const std::string& path, const MeshPlacement& placement = {});

Scene load_gltf(const std::string& path);
Scene load_ply(const std::string& path);
Scene load_obj(const std::string& path);
Scene load_stl(const std::string& path);

// The Utah teapot, tessellated from Newell's 32 Bezier patches with
// `divisions` segments per patch side, with analytic normals (and correct ones
// at the degenerate poles of the lid and bottom).
Mesh make_teapot_mesh(int divisions = 16);
// The built-in default scene: the teapot, a camera, a key light.
Scene make_teapot_scene(int divisions = 16);

// Test primitives, centred on the origin.
Mesh make_plane_mesh(float size = 2.0f, int divisions = 1);  // in XY, facing +Z
Mesh make_sphere_mesh(float radius = 1.0f, int rings = 64, int segments = 128);
Mesh make_cube_mesh(float size = 2.0f);  // 24 vertices, flat face normals

// A scene of one mesh with a white material, framing camera and default light.
Scene make_single_mesh_scene(Mesh mesh, const std::string& source);

}  // namespace toonkit
