// primitives.cpp: analytic test meshes (their normals and depths are known in
// closed form, so tests can check the renderer against them) and the scene of
// a single mesh.
#include "toonkit/loaders.h"

#include "scene/framing.h"

#include <cmath>

namespace toonkit {

Mesh make_plane_mesh(float size, int divisions) {
    divisions = std::max(divisions, 1);
    Mesh mesh;
    mesh.name = "plane";
    const int n = divisions + 1;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const float s = float(i) / divisions, t = float(j) / divisions;
            // Row 0 is the top edge (+Y) so that uv (0, 0) is the top-left, as in glTF.
            mesh.positions.emplace_back((s - 0.5f) * size, (0.5f - t) * size, 0.0f);
            mesh.normals.emplace_back(0.0f, 0.0f, 1.0f);
            mesh.uvs.emplace_back(s, t);
        }
    }
    for (int j = 0; j < divisions; ++j) {
        for (int i = 0; i < divisions; ++i) {
            const uint32_t tl = j * n + i, tr = tl + 1, bl = tl + n, br = bl + 1;
            // Counter-clockwise seen from +Z.
            mesh.indices.insert(mesh.indices.end(), {tl, bl, br, tl, br, tr});
        }
    }
    return mesh;
}

Mesh make_sphere_mesh(float radius, int rings, int segments) {
    rings = std::max(rings, 2);
    segments = std::max(segments, 3);
    Mesh mesh;
    mesh.name = "sphere";
    // One vertex per pole and no duplicated seam: the mesh is closed, so no
    // edge of it is a border for the line generators. (Hence no UVs, which
    // would need the seam split.)
    auto add = [&](const Vec3& n) {
        mesh.positions.push_back(radius * n);
        mesh.normals.push_back(n);
    };
    const double pi = 3.14159265358979323846;
    add(Vec3(0.0f, 1.0f, 0.0f));
    for (int r = 1; r < rings; ++r) {
        const double theta = pi * r / rings;  // from +Y
        for (int s = 0; s < segments; ++s) {
            const double phi = 2.0 * pi * s / segments;
            add(glm::normalize(Vec3(float(std::sin(theta) * std::sin(phi)), float(std::cos(theta)),
                                    float(std::sin(theta) * std::cos(phi)))));
        }
    }
    add(Vec3(0.0f, -1.0f, 0.0f));
    const uint32_t south = uint32_t(mesh.positions.size() - 1);
    auto ring_vertex = [&](int r, int s) { return uint32_t(1 + (r - 1) * segments + (s % segments)); };
    for (int s = 0; s < segments; ++s) {
        // phi grows from +Z towards +X, so (s, s+1) runs clockwise seen from
        // above; each triangle is ordered counter-clockwise from outside.
        mesh.indices.insert(mesh.indices.end(), {0u, ring_vertex(1, s), ring_vertex(1, s + 1)});
        for (int r = 1; r + 1 < rings; ++r) {
            const uint32_t a = ring_vertex(r, s), b = ring_vertex(r, s + 1);
            const uint32_t c = ring_vertex(r + 1, s), d = ring_vertex(r + 1, s + 1);
            mesh.indices.insert(mesh.indices.end(), {a, c, d, a, d, b});
        }
        mesh.indices.insert(mesh.indices.end(), {south, ring_vertex(rings - 1, s + 1), ring_vertex(rings - 1, s)});
    }
    return mesh;
}

Mesh make_cube_mesh(float size) {
    Mesh mesh;
    mesh.name = "cube";
    const float h = 0.5f * size;
    // Each face: outward normal and the directions of its image's right and
    // down, so that corners come out counter-clockwise seen from outside.
    struct Face {
        Vec3 normal, right, down;
    };
    const Face faces[6] = {
        {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}}, {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}},
        {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},   {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}},
        {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}},  {{0, 0, -1}, {-1, 0, 0}, {0, -1, 0}},
    };
    for (const Face& f : faces) {
        const uint32_t base = uint32_t(mesh.positions.size());
        for (int corner = 0; corner < 4; ++corner) {
            const float s = float(corner == 1 || corner == 2), t = float(corner >= 2);
            mesh.positions.push_back(h * (f.normal + (2.0f * s - 1.0f) * f.right + (2.0f * t - 1.0f) * f.down));
            mesh.normals.push_back(f.normal);
            mesh.uvs.emplace_back(s, t);
        }
        // Corners 0 top-left, 1 top-right, 2 bottom-right, 3 bottom-left: with
        // right x down = -normal, going 0 -> 3 -> 2 is counter-clockwise from outside.
        mesh.indices.insert(mesh.indices.end(), {base, base + 3, base + 2, base, base + 2, base + 1});
    }
    return mesh;
}

Scene make_single_mesh_scene(Mesh mesh, const std::string& source) {
    Scene scene;
    scene.source = source;
    scene.cleanup = finalize_mesh(mesh);
    Material material;
    material.name = "default";
    scene.materials.push_back(material);
    Instance instance;
    instance.name = mesh.name;
    scene.instances.push_back(instance);
    scene.meshes.push_back(std::move(mesh));
    scene.cameras.push_back(scene.framing_camera());
    scene.lights.push_back(scene.default_light());
    return scene;
}

}  // namespace toonkit
