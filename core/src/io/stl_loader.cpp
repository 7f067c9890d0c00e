// stl_loader.cpp: STL meshes, ascii and binary. STL stores every triangle
// with its own three corners; identical corners are merged so that the mesh
// has its real connectivity (for the line generators, for which an unshared
// edge is a border) and smooth angle-weighted normals. The facet normals of
// the file are not used: writers often leave them zero or stale.
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <charconv>
#include <cstring>
#include <unordered_map>

namespace toonkit {
namespace {

struct PositionHash {
    size_t operator()(const Vec3& p) const {
        uint32_t bits[3];
        std::memcpy(bits, &p, sizeof(bits));
        return size_t(bits[0]) * 73856093u ^ size_t(bits[1]) * 19349663u ^ size_t(bits[2]) * 83492791u;
    }
};

class MeshBuilder {
public:
    void corner(const Vec3& p) {
        // -0 and +0 are one position.
        const Vec3 key(p.x == 0.0f ? 0.0f : p.x, p.y == 0.0f ? 0.0f : p.y, p.z == 0.0f ? 0.0f : p.z);
        auto [it, inserted] = m_index.try_emplace(key, uint32_t(m_mesh.positions.size()));
        if (inserted) m_mesh.positions.push_back(key);
        m_mesh.indices.push_back(it->second);
    }
    Mesh take(const std::string& name) {
        m_mesh.name = name;
        return std::move(m_mesh);
    }

private:
    Mesh m_mesh;
    std::unordered_map<Vec3, uint32_t, PositionHash> m_index;
};

Mesh read_binary(const std::string& path, const std::string& bytes, uint32_t count) {
    MeshBuilder builder;
    for (uint32_t t = 0; t < count; ++t) {
        const char* record = bytes.data() + 84 + size_t(t) * 50;
        float v[9];
        std::memcpy(v, record + 12, sizeof(v));  // after the facet normal; STL is little endian
        for (int k = 0; k < 3; ++k) builder.corner(Vec3(v[3 * k], v[3 * k + 1], v[3 * k + 2]));
    }
    return builder.take(path);
}

Mesh read_ascii(const std::string& path, const std::string& bytes) {
    MeshBuilder builder;
    size_t pos = 0, line = 1, corners_in_facet = 0;
    auto fail = [&](const std::string& message) -> Error {
        return Error(located(path, "line " + std::to_string(line), message));
    };
    auto word = [&]() {
        while (pos < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[pos]))) {
            if (bytes[pos] == '\n') ++line;
            ++pos;
        }
        const size_t start = pos;
        while (pos < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[pos]))) ++pos;
        return std::string_view(bytes.data() + start, pos - start);
    };
    auto number = [&]() {
        const std::string_view w = word();
        float value = 0.0f;
        const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), value);
        if (w.empty()) throw fail("unexpected end of file in a vertex");
        if (ec != std::errc() || end != w.data() + w.size())
            throw fail("expected a number, found '" + std::string(w) + "'");
        return value;
    };
    bool ended = false;
    word();  // "solid"
    // The rest of the first line is the solid's name.
    while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
    for (std::string_view w = word(); !w.empty(); w = word()) {
        if (w == "vertex") {
            const float x = number(), y = number(), z = number();
            builder.corner(Vec3(x, y, z));
            ++corners_in_facet;
        } else if (w == "endloop") {
            if (corners_in_facet != 3)
                throw fail("a facet has " + std::to_string(corners_in_facet) + " vertices; STL facets have 3");
            corners_in_facet = 0;
        } else if (w == "endsolid") {
            ended = true;
            break;
        } else if (w == "facet") {
            if (word() != "normal") throw fail("expected 'normal' after 'facet'");
            for (int k = 0; k < 3; ++k) number();
        } else if (w == "outer") {
            if (word() != "loop") throw fail("expected 'loop' after 'outer'");
        } else if (w != "endfacet") {
            throw fail("unexpected '" + std::string(w) + "'");
        }
    }
    if (!ended || corners_in_facet != 0) throw fail("unexpected end of file (no endsolid)");
    return builder.take(path);
}

}  // namespace

Scene load_stl(const std::string& path) {
    const std::string bytes = read_file_bytes(path);
    // Binary files may also begin with "solid"; the size decides: a binary
    // file is exactly 84 bytes plus 50 per triangle.
    if (bytes.size() >= 84) {
        uint32_t count = 0;
        std::memcpy(&count, bytes.data() + 80, 4);
        if (bytes.size() == 84 + size_t(count) * 50) return make_single_mesh_scene(read_binary(path, bytes, count), path);
    }
    const bool ascii = bytes.compare(0, 5, "solid") == 0;
    if (ascii) return make_single_mesh_scene(read_ascii(path, bytes), path);
    if (bytes.size() < 84)
        throw Error(located(path, "byte " + std::to_string(bytes.size()),
                            "truncated: a binary STL has an 84-byte header"));
    uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    throw Error(located(path, "byte 80",
                        "binary STL header says " + std::to_string(count) + " triangles, which take " +
                            std::to_string(84 + size_t(count) * 50) + " bytes, but the file has " +
                            std::to_string(bytes.size())));
}

}  // namespace toonkit
