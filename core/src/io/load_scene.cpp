// load_scene.cpp: picks the loader for a scene file by its extension.
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <cmath>
#include <filesystem>

namespace toonkit {

MeshPlacement::Up parse_up_axis(const std::string& name, const std::string& place) {
    if (name == "y" || name == "Y") return MeshPlacement::Up::Y;
    if (name == "z" || name == "Z") return MeshPlacement::Up::Z;
    throw Error(located("", place, "'" + name + "' is not an up axis (y or z)"));
}

namespace {

// The bare mesh's one instance, turned from +Z up to +Y up ((x, y, z) ->
// (x, z, -y), a rotation) and scaled.
Scene placed(Scene scene, const MeshPlacement& placement) {
    Mat4 m(placement.scale);
    m[3][3] = 1.0f;
    if (placement.up == MeshPlacement::Up::Z) {
        Mat4 rotate(1.0f);
        rotate[1] = Vec4(0, 0, -1, 0);  // +Y goes to -Z
        rotate[2] = Vec4(0, 1, 0, 0);   // +Z goes to +Y
        m = rotate * m;
    }
    for (Instance& instance : scene.instances) instance.object_to_world = m * instance.object_to_world;
    return scene;
}

}  // namespace

Scene load_scene(const std::string& path, const MeshPlacement& placement) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(located(path, "", "no such file"));
    if (!(placement.scale > 0.0f) || !std::isfinite(placement.scale))
        throw Error(located(path, "scale", "must be a positive number, not " + std::to_string(placement.scale)));
    const std::string ext = lower_extension(path);
    if (ext == ".gltf" || ext == ".glb") {
        if (placement.up != MeshPlacement::Up::Y || placement.scale != 1.0f)
            throw Error(located(path, "", "a glTF scene is placed by its own nodes (+Y up, in metres): the up "
                                          "axis and scale are for bare meshes (.ply .obj .stl)"));
        return load_gltf(path);
    }
    if (ext == ".ply") return placed(load_ply(path), placement);
    if (ext == ".obj") return placed(load_obj(path), placement);
    if (ext == ".stl") return placed(load_stl(path), placement);
    throw Error(located(path, "", "unknown scene format '" + ext +
                                      "' (toonkit reads .gltf, .glb, .ply, .obj and .stl)"));
}

}  // namespace toonkit
