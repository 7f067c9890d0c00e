// load_scene.cpp: picks the loader for a scene file by its extension.
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <filesystem>

namespace toonkit {

Scene load_scene(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(located(path, "", "no such file"));
    const std::string ext = lower_extension(path);
    if (ext == ".gltf" || ext == ".glb") return load_gltf(path);
    if (ext == ".ply") return load_ply(path);
    if (ext == ".obj") return load_obj(path);
    if (ext == ".stl") return load_stl(path);
    throw Error(located(path, "", "unknown scene format '" + ext +
                                      "' (toonkit reads .gltf, .glb, .ply, .obj and .stl)"));
}

}  // namespace toonkit
