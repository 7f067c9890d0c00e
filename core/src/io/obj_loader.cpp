// obj_loader.cpp: Wavefront OBJ meshes: v, vn, vt and f (every index form,
// negative ones included); polygons are fan-triangulated. Materials: mtllib
// and usemtl, with each .mtl material's diffuse colour (Kd, linear, as
// Blender writes its base colour) and diffuse texture (map_Kd, sRGB, as a
// glTF base-colour texture); a missing .mtl or texture is a warning and the
// render goes on without it. Groups and free-form geometry are not read.
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"

#include "io/file_bytes.h"

#include <charconv>
#include <filesystem>
#include <map>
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

// Calls fn(line number from 1, the line without its end) for each line of
// `bytes` (LF or CRLF).
template <typename F>
void for_each_line(const std::string& bytes, F&& fn) {
    size_t line = 0;
    for (size_t pos = 0; pos < bytes.size();) {
        size_t end = bytes.find('\n', pos);
        if (end == std::string::npos) end = bytes.size();
        std::string_view text(bytes.data() + pos, end - pos);
        pos = end + 1;
        if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
        fn(++line, text);
    }
}

// The materials of the .mtl files an OBJ names, by name, with the textures
// they read (a texture read once however many materials use it).
struct MtlLibrary {
    std::vector<Material> materials;
    std::map<std::string, uint32_t> by_name;
    std::vector<Texture> textures;
    std::map<std::string, int> texture_of;  // by resolved path
    std::vector<std::string> warnings;

    int texture(const std::filesystem::path& file, const std::string& place) {
        const std::string key = file.string();
        if (auto found = texture_of.find(key); found != texture_of.end()) return found->second;
        int index = -1;
        std::error_code ec;
        if (!std::filesystem::exists(file, ec)) {
            warnings.push_back(place + ": '" + file.filename().string() + "' not found (looked for " + key +
                               "); rendering without it");
        } else {
            try {
                const ImageRGBA image = read_image_rgba(key);
                Texture t;
                t.name = key;
                t.width = image.width();
                t.height = image.height();
                t.rgba.assign(image.data(), image.data() + size_t(image.width()) * size_t(image.height()) * 4);
                index = int(textures.size());
                textures.push_back(std::move(t));
            } catch (const Error& e) {
                warnings.push_back(place + ": " + e.what() + "; rendering without it");
            }
        }
        texture_of[key] = index;
        return index;
    }

    void read(const std::filesystem::path& file, const std::string& obj_place) {
        std::error_code ec;
        if (!std::filesystem::exists(file, ec)) {
            warnings.push_back(obj_place + ": mtllib '" + file.filename().string() + "' not found (looked for " +
                               file.string() + "); its materials are left out");
            return;
        }
        const std::string path = file.string();
        const std::string bytes = read_file_bytes(path);
        Material* current = nullptr;
        for_each_line(bytes, [&](size_t line, std::string_view text) {
            LineParser parser(path, line, text);
            const std::string_view keyword = parser.word();
            if (keyword == "newmtl") {
                const std::string name(parser.word());
                if (name.empty()) parser.fail("newmtl needs a name");
                by_name[name] = uint32_t(materials.size());
                Material m;
                m.name = name;
                materials.push_back(m);
                current = &materials.back();
            } else if (keyword == "Kd" || keyword == "map_Kd") {
                if (!current) parser.fail(std::string(keyword) + " before any newmtl");
                if (keyword == "Kd") {
                    float kd[3];
                    parser.numbers(kd, 3, 3, "a diffuse colour");
                    current->base_color = Vec4(kd[0], kd[1], kd[2], current->base_color.w);
                } else {
                    // Options (-s, -o, ...) come first; the file name is the last word.
                    std::string_view name, w;
                    while (!(w = parser.word()).empty()) name = w;
                    if (name.empty()) parser.fail("map_Kd needs a file name");
                    const std::string place = located(path, "line " + std::to_string(line), "map_Kd");
                    current->base_color_texture = texture(file.parent_path() / std::string(name), place);
                }
            }
            // Everything else (Ka, Ks, Ns, d, illum, ...) has no part in a cel look.
        });
    }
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
    MtlLibrary library;
    MeshVector<uint32_t> triangle_materials;  // per triangle: index into library.materials, or kNoMaterial
    constexpr uint32_t kNoMaterial = UINT32_MAX;
    uint32_t material = kNoMaterial;
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    for_each_line(bytes, [&](size_t line, std::string_view text) {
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
            for (size_t i = 1; i + 1 < polygon.size(); ++i) {
                indices.insert(indices.end(), {polygon[0], polygon[i], polygon[i + 1]});
                triangle_materials.push_back(material);
            }
        } else if (keyword == "mtllib") {
            const std::string place = located(path, "line " + std::to_string(line), "");
            for (std::string_view w = parser.word(); !w.empty(); w = parser.word())
                library.read(folder / std::string(w), place);
        } else if (keyword == "usemtl") {
            const std::string name(parser.word());
            auto found = library.by_name.find(name);
            if (found == library.by_name.end()) {
                library.warnings.push_back(located(path, "line " + std::to_string(line),
                                                   "usemtl '" + name + "': no such material in the mtllib files; "
                                                   "its faces get the default material"));
                material = kNoMaterial;
            } else {
                material = found->second;
            }
        }
        // Everything else (o, g, s, l, p, comments) draws no triangle.
    });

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
    // Materials: the .mtl ones the faces use, in the library's order, and the
    // default one (white) for faces before any usemtl or naming none.
    std::vector<Material> materials;
    bool any_material = false, any_default = false;
    for (uint32_t m : triangle_materials) (m == kNoMaterial ? any_default : any_material) = true;
    if (any_material) {
        if (any_default) {
            Material fallback;
            fallback.name = "default";
            materials.push_back(fallback);
        }
        const uint32_t offset = any_default ? 1 : 0;
        for (const Material& m : library.materials) materials.push_back(m);
        for (uint32_t& m : triangle_materials) m = m == kNoMaterial ? 0 : m + offset;
        mesh.triangle_materials = std::move(triangle_materials);
    }
    Scene scene = make_single_mesh_scene(std::move(mesh), path);
    if (any_material) {
        scene.materials = std::move(materials);
        scene.textures = std::move(library.textures);
    }
    scene.warnings = std::move(library.warnings);
    return scene;
}

}  // namespace toonkit
