// obj_loader.cpp: Wavefront OBJ meshes: v, vn, vt and f (every index form,
// negative ones included); polygons are fan-triangulated. Materials (mtllib,
// usemtl), groups and free-form geometry are not read.
#include "toonkit/error.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <charconv>
#include <string_view>
#include <unordered_map>

namespace toonkit {
namespace {

struct Corner {
    int position = -1, uv = -1, normal = -1;  // 0-based; -1 when absent
    bool operator==(const Corner&) const = default;
};
struct CornerHash {
    size_t operator()(const Corner& c) const {
        return size_t(c.position) * 73856093u ^ size_t(c.uv) * 19349663u ^ size_t(c.normal) * 83492791u;
    }
};

class LineParser {
public:
    LineParser(const std::string& path, size_t line, std::string_view text)
        : m_path(path), m_line(line), m_text(text) {}

    [[noreturn]] void fail(const std::string& message) const {
        throw Error(located(m_path, "line " + std::to_string(m_line), message));
    }

    // The next whitespace-separated word, or an empty view at the end.
    std::string_view word() {
        while (m_pos < m_text.size() && (m_text[m_pos] == ' ' || m_text[m_pos] == '\t')) ++m_pos;
        const size_t start = m_pos;
        while (m_pos < m_text.size() && m_text[m_pos] != ' ' && m_text[m_pos] != '\t') ++m_pos;
        return m_text.substr(start, m_pos - start);
    }

    // Reads up to `max_count` numbers, at least `min_count`.
    int numbers(float* out, int min_count, int max_count, const char* what) {
        int count = 0;
        for (std::string_view w = word(); !w.empty() && count < max_count; w = word()) {
            const auto [end, ec] = std::from_chars(w.data(), w.data() + w.size(), out[count]);
            if (ec != std::errc() || end != w.data() + w.size())
                fail(std::string("expected a number in ") + what + ", found '" + std::string(w) + "'");
            ++count;
        }
        if (count < min_count)
            fail(std::string("expected ") + std::to_string(min_count) + " numbers in " + what + ", found " +
                 std::to_string(count));
        return count;
    }

    // Resolves one index of a face corner: 1-based, or negative from the end.
    int index(std::string_view text, size_t available, const char* kind, const char* plural) const {
        int value = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (ec != std::errc() || end != text.data() + text.size())
            fail(std::string("bad ") + kind + " index '" + std::string(text) + "'");
        const long long resolved = value < 0 ? (long long)available + value : (long long)value - 1;
        if (value == 0 || resolved < 0 || resolved >= (long long)available)
            fail(std::string(kind) + " index " + std::to_string(value) + " out of range (" +
                 std::to_string(available) + " " + plural + ")");
        return int(resolved);
    }

private:
    const std::string& m_path;
    size_t m_line;
    std::string_view m_text;
    size_t m_pos = 0;
};

}  // namespace

Scene load_obj(const std::string& path) {
    const std::string bytes = read_file_bytes(path);
    std::vector<Vec3> positions, normals;
    std::vector<Vec2> uvs;
    std::unordered_map<Corner, uint32_t, CornerHash> corner_index;
    std::vector<Corner> corners;  // one per output vertex
    MeshVector<uint32_t> indices;
    std::vector<uint32_t> polygon;
    size_t line = 0;
    for (size_t pos = 0; pos < bytes.size();) {
        size_t end = bytes.find('\n', pos);
        if (end == std::string::npos) end = bytes.size();
        std::string_view text(bytes.data() + pos, end - pos);
        pos = end + 1;
        ++line;
        if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
        LineParser parser(path, line, text);
        const std::string_view keyword = parser.word();
        float v[4];
        if (keyword == "v") {
            parser.numbers(v, 3, 4, "a vertex");
            positions.emplace_back(v[0], v[1], v[2]);
        } else if (keyword == "vn") {
            parser.numbers(v, 3, 3, "a normal");
            normals.emplace_back(v[0], v[1], v[2]);
        } else if (keyword == "vt") {
            v[1] = 0.0f;
            parser.numbers(v, 1, 3, "a texture coordinate");
            // OBJ's v grows upwards; toonkit's (glTF's) grows downwards.
            uvs.emplace_back(v[0], 1.0f - v[1]);
        } else if (keyword == "f") {
            polygon.clear();
            for (std::string_view w = parser.word(); !w.empty(); w = parser.word()) {
                Corner corner;
                const size_t slash1 = w.find('/');
                corner.position = parser.index(w.substr(0, slash1), positions.size(), "vertex", "vertices");
                if (slash1 != std::string_view::npos) {
                    const std::string_view rest = w.substr(slash1 + 1);
                    const size_t slash2 = rest.find('/');
                    const std::string_view uv_text = rest.substr(0, slash2);
                    if (!uv_text.empty()) corner.uv = parser.index(uv_text, uvs.size(), "texture coordinate", "texture coordinates");
                    if (slash2 != std::string_view::npos)
                        corner.normal = parser.index(rest.substr(slash2 + 1), normals.size(), "normal", "normals");
                }
                // A vertex is split wherever its uv or normal differs between faces.
                auto [it, inserted] = corner_index.try_emplace(corner, uint32_t(corners.size()));
                if (inserted) corners.push_back(corner);
                polygon.push_back(it->second);
            }
            if (polygon.size() < 3)
                parser.fail("a face needs at least 3 vertices, found " + std::to_string(polygon.size()));
            for (size_t i = 1; i + 1 < polygon.size(); ++i)
                indices.insert(indices.end(), {polygon[0], polygon[i], polygon[i + 1]});
        }
        // Everything else (o, g, s, usemtl, mtllib, l, p, comments) draws no triangle.
    }

    Mesh mesh;
    mesh.name = path;
    bool any_uv = false, any_normal = false;
    for (const Corner& c : corners) {
        any_uv |= c.uv >= 0;
        any_normal |= c.normal >= 0;
    }
    for (const Corner& c : corners) {
        mesh.positions.push_back(positions[c.position]);
        // A corner without a normal gets a zero one, which finalize_mesh
        // replaces by the computed normal; a corner without a uv gets (0, 0).
        if (any_normal) mesh.normals.push_back(c.normal >= 0 ? normals[c.normal] : Vec3(0.0f));
        if (any_uv) mesh.uvs.push_back(c.uv >= 0 ? uvs[c.uv] : Vec2(0.0f));
    }
    mesh.indices = std::move(indices);
    return make_single_mesh_scene(std::move(mesh), path);
}

}  // namespace toonkit
