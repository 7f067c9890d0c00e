// test_loaders.cpp: the scene loaders on the fixtures of tests/data (written
// by hand or by tests/data/make_fixtures.py, and one glTF exported by Blender
// 3.4 with tests/data/make_blender_fixture.py), and on malformed copies of
// them, whose errors must name the file and the place.
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <clocale>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

using namespace toonkit;
namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(TOONKIT_SOURCE_DIR) + "/tests/data/";

void expect_vec3_near(const Vec3& a, const Vec3& b, float tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// A scratch folder per test, holding modified copies of the fixtures.
class Scratch {
public:
    Scratch() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        m_dir = fs::temp_directory_path() / ("toonkit_test_loaders_" + std::string(info->name()));
        fs::remove_all(m_dir);
        fs::create_directories(m_dir);
    }
    ~Scratch() { fs::remove_all(m_dir); }
    std::string write(const std::string& name, const std::string& bytes) const {
        const std::string path = (m_dir / name).string();
        std::ofstream(path, std::ios::binary) << bytes;
        return path;
    }
    std::string copy(const std::string& fixture) const { return write(fixture, slurp(kData + fixture)); }

private:
    fs::path m_dir;
};

// The message of the Error that `load` throws; fails the test if none.
template <class F>
std::string error_of(F load) {
    try {
        load();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no toonkit::Error thrown";
    return "";
}

#define EXPECT_CONTAINS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << (text)

std::map<std::pair<uint32_t, uint32_t>, int> edge_uses(const Mesh& mesh) {
    std::map<std::pair<uint32_t, uint32_t>, int> uses;
    for (size_t t = 0; t < mesh.triangle_count(); ++t)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = mesh.indices[3 * t + k], b = mesh.indices[3 * t + (k + 1) % 3];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    return uses;
}

void expect_bare_mesh_scene(const Scene& s, const std::string& path) {
    EXPECT_EQ(s.source, path);
    ASSERT_EQ(s.meshes.size(), 1u);
    ASSERT_EQ(s.instances.size(), 1u);
    ASSERT_EQ(s.materials.size(), 1u);
    ASSERT_EQ(s.cameras.size(), 1u);
    ASSERT_EQ(s.lights.size(), 1u);
    EXPECT_EQ(s.instances[0].object_id, 1u);
    expect_vec3_near(s.cameras[0].position(), s.framing_camera().position(), 1e-5f);
    expect_vec3_near(s.lights[0].direction, s.default_light().direction, 1e-6f);
    EXPECT_NO_THROW(s.check_renderable());
}

// The tetrahedron of the binary fixtures: (0,0,0), X, Y, Z.
void expect_tetrahedron(const Mesh& m) {
    ASSERT_EQ(m.positions.size(), 4u);
    ASSERT_EQ(m.triangle_count(), 4u);
    for (const auto& [edge, uses] : edge_uses(m)) EXPECT_EQ(uses, 2);  // closed
    // The corner at the origin has three right angles, so its angle-weighted
    // normal is -(1, 1, 1) / sqrt(3) (the three faces there face -X, -Y, -Z).
    for (size_t i = 0; i < 4; ++i)
        if (m.positions[i] == Vec3(0.0f)) expect_vec3_near(m.normals[i], -glm::normalize(Vec3(1.0f)), 1e-6f);
    // Every face is wound outwards: away from the centroid (1/4, 1/4, 1/4).
    for (size_t t = 0; t < 4; ++t) {
        const Vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]],
                   c = m.positions[m.indices[3 * t + 2]];
        EXPECT_GT(glm::dot(glm::cross(b - a, c - a), (a + b + c) / 3.0f - Vec3(0.25f)), 0.0f);
    }
}

}  // namespace

TEST(Ply, test01_ascii_quad_and_triangle_with_normals_and_uvs) {
    const std::string path = kData + "quad_ascii.ply";
    const Scene s = load_ply(path);
    expect_bare_mesh_scene(s, path);
    const Mesh& m = s.meshes[0];
    ASSERT_EQ(m.positions.size(), 5u);
    // The quad (0 1 2 3) becomes a fan of two; the triangle stays one.
    EXPECT_EQ(m.indices, (MeshVector<uint32_t>{0, 1, 2, 0, 2, 3, 1, 4, 2}));
    // The file's normal (0, 0, 2) is renormalized.
    expect_vec3_near(m.normals[0], Vec3(0, 0, 1), 1e-6f);
    // s, t are read as uvs, t flipped to toonkit's top-left origin.
    ASSERT_EQ(m.uvs.size(), 5u);
    EXPECT_EQ(m.uvs[4], Vec2(1.0f, 0.75f));
    EXPECT_EQ(m.uvs[3], Vec2(0.0f, 0.0f));
}

TEST(Ply, test02_binary_little_and_big_endian_skip_unread_properties) {
    for (const char* name : {"tetra_le.ply", "tetra_be.ply"}) {
        SCOPED_TRACE(name);
        const Scene s = load_ply(kData + name);
        expect_bare_mesh_scene(s, kData + name);
        expect_tetrahedron(s.meshes[0]);
        EXPECT_TRUE(s.meshes[0].uvs.empty());
    }
}

TEST(Ply, test03_malformed_files_name_the_line_or_byte) {
    Scratch scratch;
    const std::string ascii = slurp(kData + "quad_ascii.ply");
    // Truncated in the face list: the last line is gone.
    const std::string truncated = scratch.write("truncated.ply", ascii.substr(0, ascii.rfind("3 1 4 2")));
    EXPECT_CONTAINS(error_of([&] { load_ply(truncated); }), truncated + ": line 22: unexpected end of file reading face 1");
    // A face index past the 5 vertices, on line 22 (face 1).
    std::string bad = ascii;
    bad.replace(bad.rfind("3 1 4 2"), 7, "3 1 9 2");
    const std::string bad_index = scratch.write("bad_index.ply", bad);
    EXPECT_CONTAINS(error_of([&] { load_ply(bad_index); }),
                    bad_index + ": line 22: face 1: vertex index 9 out of range (5 vertices)");
    // An index beyond any integer type (found by fuzz_ply: the message cast
    // it to long long, which is undefined behaviour) or not a number.
    for (const auto& [index, shown] : {std::pair<std::string, std::string>{"1e30", "1e+30"},
                                       {"nan", "nan"}, {"-3", "-3"}}) {
        bad = ascii;
        bad.replace(bad.rfind("3 1 4 2"), 7, "3 1 " + index + " 2");
        const std::string huge = scratch.write("huge_index.ply", bad);
        EXPECT_CONTAINS(error_of([&] { load_ply(huge); }),
                        huge + ": line 22: face 1: vertex index " + shown + " out of range (5 vertices)");
    }
    // A word where a number belongs, line 16 (the first vertex).
    bad = ascii;
    bad.replace(bad.find("0 0 0 0 0 2 0 0"), 1, "x");
    const std::string bad_number = scratch.write("bad_number.ply", bad);
    EXPECT_CONTAINS(error_of([&] { load_ply(bad_number); }),
                    bad_number + ": line 16: vertex 0: expected a number, found 'x'");
    // An unknown header keyword names its line.
    bad = ascii;
    bad.replace(bad.find("comment"), 7, "kommentar");
    const std::string bad_header = scratch.write("bad_header.ply", bad);
    EXPECT_CONTAINS(error_of([&] { load_ply(bad_header); }), bad_header + ": line 3: unknown header keyword 'kommentar'");
    // Binary, cut inside the faces: the header is 231 bytes (see make_fixtures.py),
    // the vertices 4 x 13, each face 1 + 12; cut 5 bytes into face 2, so the
    // read of its second index, at the cut, finds nothing.
    const std::string binary = slurp(kData + "tetra_le.ply");
    const size_t header = binary.find("end_header\n") + 11;
    const size_t cut = header + 4 * 13 + 2 * 13 + 5;
    const std::string binary_cut = scratch.write("cut.ply", binary.substr(0, cut));
    EXPECT_CONTAINS(error_of([&] { load_ply(binary_cut); }),
                    binary_cut + ": byte " + std::to_string(cut) + ": unexpected end of file reading face 2");
    // A list count of 2 is not a face: named with the byte where the face starts.
    std::string two = binary;
    two[header + 4 * 13 + 13] = 2;
    const std::string two_path = scratch.write("two.ply", two);
    EXPECT_CONTAINS(error_of([&] { load_ply(two_path); }),
                    two_path + ": byte " + std::to_string(header + 4 * 13 + 13) + ": face 1 has 2 vertices");
}

TEST(Ply, test04_an_ascii_ply_loads_the_same_under_a_comma_decimal_locale) {
    // Issue 22: a host that sets a German locale (Blender, a notebook) made
    // strtod stop at the '.' of "0.25". The locale is built here with
    // Debian's localedef into a folder of the test's own (LOCPATH), so no
    // system locale is needed.
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / "toonkit_test_locale";
    std::filesystem::create_directories(dir);
    const std::string build = "localedef -i de_DE -f UTF-8 '" + (dir / "de_DE.UTF-8").string() + "' >/dev/null 2>&1";
    if (std::system(build.c_str()) != 0 && !std::filesystem::exists(dir / "de_DE.UTF-8"))
        GTEST_SKIP() << "localedef could not build de_DE.UTF-8 (Debian's locales package)";
    setenv("LOCPATH", dir.c_str(), 1);
    if (!std::setlocale(LC_NUMERIC, "de_DE.UTF-8")) GTEST_SKIP() << "de_DE.UTF-8 built but not loadable";
    ASSERT_EQ(std::strtod("0,25", nullptr), 0.25);  // the locale is in force
    const std::string path = kData + "quad_ascii.ply";
    const Scene german = load_ply(path);
    std::setlocale(LC_NUMERIC, "C");
    const Scene c = load_ply(path);
    ASSERT_EQ(german.meshes[0].uvs.size(), c.meshes[0].uvs.size());
    EXPECT_EQ(german.meshes[0].uvs[4], Vec2(1.0f, 0.75f));
    EXPECT_EQ(german.meshes[0].positions, c.meshes[0].positions);
    EXPECT_EQ(german.meshes[0].normals, c.meshes[0].normals);
}

TEST(Obj, test01_quads_negative_indices_and_vertex_splits) {
    const std::string path = kData + "cube.obj";
    const Scene s = load_obj(path);
    expect_bare_mesh_scene(s, path);
    const Mesh& m = s.meshes[0];
    // 6 quads -> 12 triangles; 8 positions, each in 3 faces with 3 different
    // normals -> 24 vertices.
    EXPECT_EQ(m.triangle_count(), 12u);
    EXPECT_EQ(m.positions.size(), 24u);
    ASSERT_EQ(m.normals.size(), 24u);
    ASSERT_EQ(m.uvs.size(), 24u);
    // Every triangle faces outwards, and its vertex normals are its face normal:
    // the file's vn for five faces, computed ones for the bottom face (no vn).
    for (size_t t = 0; t < 12; ++t) {
        const Vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]],
                   c = m.positions[m.indices[3 * t + 2]];
        const Vec3 n = glm::normalize(glm::cross(b - a, c - a));
        EXPECT_GT(glm::dot(n, a + b + c), 0.0f) << t;
        for (int k = 0; k < 3; ++k) expect_vec3_near(m.normals[m.indices[3 * t + k]], n, 1e-6f);
    }
    // The top face's first corner is v 4 with vt 1 = (0, 0), flipped to (0, 1).
    for (size_t i = 0; i < m.positions.size(); ++i)
        if (m.positions[i] == Vec3(-1, 1, -1) && m.normals[i] == Vec3(0, 1, 0)) {
            EXPECT_EQ(m.uvs[i], Vec2(0.0f, 1.0f));
        }
}

TEST(Obj, test02_malformed_files_name_the_line) {
    Scratch scratch;
    const std::string obj = slurp(kData + "cube.obj");
    std::string bad = obj;
    bad.replace(bad.find("f 1 2 6 5"), 9, "f 1 2 6 9");
    const std::string out_of_range = scratch.write("range.obj", bad);
    EXPECT_CONTAINS(error_of([&] { load_obj(out_of_range); }),
                    out_of_range + ": line 26: vertex index 9 out of range (8 vertices)");
    bad = obj;
    bad.replace(bad.find("f 1 2 6 5"), 9, "f 1 2 6 -9");
    const std::string negative = scratch.write("negative.obj", bad);
    EXPECT_CONTAINS(error_of([&] { load_obj(negative); }), negative + ": line 26: vertex index -9 out of range");
    bad = obj;
    bad.replace(bad.find("f 2//3"), 6, "f 2//7");
    const std::string normal = scratch.write("normal.obj", bad);
    EXPECT_CONTAINS(error_of([&] { load_obj(normal); }), normal + ": line 23: normal index 7 out of range (5 normals)");
    bad = obj;
    bad.replace(bad.find("v 1 -1 -1"), 9, "v 1 -1");
    const std::string short_vertex = scratch.write("short.obj", bad);
    EXPECT_CONTAINS(error_of([&] { load_obj(short_vertex); }), short_vertex + ": line 4: expected 3 numbers in a vertex");
    const std::string two = scratch.write("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
    EXPECT_CONTAINS(error_of([&] { load_obj(two); }), two + ": line 3: a face needs at least 3 vertices");
}

TEST(Obj, test03_mtl_diffuse_colours_and_textures_and_what_is_missing) {
    Scratch scratch;
    // A 2x1 texture: red then blue (display values, decoded to linear on read).
    ImageRGBA texels(2, 1);
    const float texel[8] = {1, 0, 0, 1, 0, 0, 1, 1};
    std::copy(texel, texel + 8, texels.data());
    const std::string png = scratch.write("wood.png", "");
    write_image(png, texels);
    scratch.write("looks.mtl",
                  "# two looks\nnewmtl Red\nKd 0.8 0.1 0.1\nKs 1 1 1\n"
                  "newmtl Wood\nKd 1 1 1\nmap_Kd -s 1 1 1 wood.png\n"
                  "newmtl Gone\nmap_Kd nowhere.png\n");
    const std::string obj = scratch.write(
        "looks.obj",
        "mtllib looks.mtl missing.mtl\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "f 1 2 3\n"                       // before any usemtl: the default material
        "usemtl Red\nf 1 3 4\n"
        "usemtl Wood\nf 1/1 2/2 3/3 4/4\n"  // a quad: two triangles
        "usemtl Nope\nf 2 3 4\n");
    const Scene scene = load_obj(obj);
    ASSERT_EQ(scene.materials.size(), 4u);  // default, then Red, Wood, Gone in the library's order
    EXPECT_EQ(scene.materials[0].name, "default");
    EXPECT_EQ(scene.materials[1].name, "Red");
    EXPECT_FLOAT_EQ(scene.materials[1].base_color.x, 0.8f);  // Kd as it is: linear
    EXPECT_FLOAT_EQ(scene.materials[1].base_color.y, 0.1f);
    EXPECT_EQ(scene.materials[1].base_color_texture, -1);
    ASSERT_EQ(scene.textures.size(), 1u);
    EXPECT_EQ(scene.materials[2].base_color_texture, 0);
    EXPECT_EQ(scene.textures[0].width, 2);
    EXPECT_FLOAT_EQ(scene.textures[0].rgba[0], 1.0f);
    EXPECT_FLOAT_EQ(scene.textures[0].rgba[6], 1.0f);
    EXPECT_EQ(scene.materials[3].base_color_texture, -1);  // its texture is missing
    const Mesh& mesh = scene.meshes[0];
    EXPECT_EQ(mesh.triangle_materials, (MeshVector<uint32_t>{0, 1, 2, 2, 0}));
    ASSERT_EQ(scene.warnings.size(), 3u);
    const std::string dir = fs::path(obj).parent_path().string();
    EXPECT_EQ(scene.warnings[0], dir + "/looks.mtl: line 9: map_Kd: 'nowhere.png' not found (looked for " + dir +
                                     "/nowhere.png); rendering without it");
    EXPECT_EQ(scene.warnings[1], obj + ": line 1: mtllib 'missing.mtl' not found (looked for " + dir +
                                     "/missing.mtl); its materials are left out");
    EXPECT_EQ(scene.warnings[2],
              obj + ": line 15: usemtl 'Nope': no such material in the mtllib files; its faces get the default material");
    // Without any usemtl the scene is as before: one white material, no per-triangle ones.
    const Scene plain = load_obj(scratch.write("plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    EXPECT_EQ(plain.materials.size(), 1u);
    EXPECT_TRUE(plain.meshes[0].triangle_materials.empty());
    EXPECT_TRUE(plain.warnings.empty());
}

TEST(Placement, test01_a_z_up_mesh_stands_up_and_scales_and_a_gltf_refuses_both) {
    Scratch scratch;
    // A stick along +Z from 0 to 4, thin in X and Y: how Blender writes an
    // upright object to OBJ or STL with +Z up.
    const std::string obj = scratch.write("stick.obj", "v -0.1 -0.1 0\nv 0.1 -0.1 0\nv 0 0.1 4\nf 1 2 3\n");
    Vec3 lo, hi;
    load_scene(obj).bounds(lo, hi);
    EXPECT_FLOAT_EQ(hi.z, 4.0f);  // as in the file: lying along Z
    MeshPlacement z_up;
    z_up.up = MeshPlacement::Up::Z;
    load_scene(obj, z_up).bounds(lo, hi);
    EXPECT_FLOAT_EQ(hi.y, 4.0f);  // standing along +Y
    EXPECT_FLOAT_EQ(lo.y, 0.0f);
    EXPECT_NEAR(hi.z, 0.1f, 1e-6f);  // the file's -Y is toonkit's +Z: (x, y, z) -> (x, z, -y)
    z_up.scale = 2.0f;
    load_scene(obj, z_up).bounds(lo, hi);
    EXPECT_FLOAT_EQ(hi.y, 8.0f);
    MeshPlacement bad;
    bad.scale = 0.0f;
    EXPECT_CONTAINS(error_of([&] { load_scene(obj, bad); }), obj + ": scale: must be a positive number");
    const std::string gltf = scratch.copy("scene.gltf");
    scratch.copy("scene.bin");
    EXPECT_CONTAINS(error_of([&] { load_scene(gltf, z_up); }),
                    gltf + ": a glTF scene is placed by its own nodes (+Y up, in metres)");
    EXPECT_EQ(error_of([&] { parse_up_axis("x", "--up"); }), "--up: 'x' is not an up axis (y or z)");
}

TEST(Stl, test01_ascii_and_binary_give_the_same_welded_tetrahedron) {
    for (const char* name : {"tetra_ascii.stl", "tetra_binary.stl"}) {
        SCOPED_TRACE(name);
        const Scene s = load_stl(kData + name);
        expect_bare_mesh_scene(s, kData + name);
        expect_tetrahedron(s.meshes[0]);
    }
}

TEST(Stl, test02_malformed_files_name_the_place) {
    Scratch scratch;
    const std::string binary = slurp(kData + "tetra_binary.stl");
    const std::string cut = scratch.write("cut.stl", binary.substr(0, binary.size() - 7));
    EXPECT_CONTAINS(error_of([&] { load_stl(cut); }),
                    cut + ": byte 80: binary STL header says 4 triangles, which take 284 bytes, but the file has 277");
    const std::string ascii = slurp(kData + "tetra_ascii.stl");
    const std::string ascii_cut = scratch.write("cut_ascii.stl", ascii.substr(0, ascii.find("endsolid")));
    EXPECT_CONTAINS(error_of([&] { load_stl(ascii_cut); }), ascii_cut + ": line 30: unexpected end of file (no endsolid)");
    std::string bad = ascii;
    bad.replace(bad.find("vertex 0 1 0"), 12, "vertex 0 one 0");
    const std::string bad_number = scratch.write("bad.stl", bad);
    EXPECT_CONTAINS(error_of([&] { load_stl(bad_number); }), bad_number + ": line 5: expected a number, found 'one'");
    const std::string tiny = scratch.write("tiny.stl", "abc");
    EXPECT_CONTAINS(error_of([&] { load_stl(tiny); }), tiny + ": byte 3: truncated");
}

TEST(Gltf, test01_hierarchy_materials_texture_cameras_and_lights) {
    const std::string path = kData + "scene.gltf";
    const Scene s = load_gltf(path);
    EXPECT_EQ(s.source, path);
    // One mesh of two primitives on one node: one object, its two primitives
    // one Mesh whose triangles keep their primitives' materials.
    ASSERT_EQ(s.meshes.size(), 1u);
    ASSERT_EQ(s.instances.size(), 1u);
    EXPECT_EQ(s.instances[0].object_id, 1u);
    EXPECT_EQ(s.triangle_count(), 4u);
    const Mesh& quad = s.meshes[0];
    ASSERT_EQ(quad.triangle_materials.size(), 4u);
    // root (translate +1 Y) * quad (90 deg about Y, scale 2): local (1, 0, 0)
    // -> rotated to (0, 0, -1) -> scaled (0, 0, -2) -> (0, 1, -2).
    for (const Instance& instance : s.instances) {
        expect_vec3_near(Vec3(instance.object_to_world * Vec4(1, 0, 0, 1)), Vec3(0, 1, -2), 1e-6f);
        expect_vec3_near(Vec3(instance.object_to_world * Vec4(0, 1, 0, 1)), Vec3(0, 3, 0), 1e-6f);
    }
    // Materials: the textured one (primitive 0's triangles, and the
    // instance's), and glTF's default for the primitive without one.
    const Material& checker = s.materials[quad.triangle_materials[0]];
    EXPECT_EQ(s.instances[0].material, quad.triangle_materials[0]);
    EXPECT_EQ(quad.triangle_materials[1], quad.triangle_materials[0]);
    EXPECT_EQ(checker.name, "checker");
    EXPECT_TRUE(checker.double_sided);
    EXPECT_EQ(checker.base_color, Vec4(1.0f, 0.5f, 0.25f, 1.0f));
    const Material& plain = s.materials[quad.triangle_materials[2]];
    EXPECT_EQ(quad.triangle_materials[3], quad.triangle_materials[2]);
    EXPECT_EQ(plain.base_color, Vec4(1.0f));
    EXPECT_EQ(plain.base_color_texture, -1);
    EXPECT_FALSE(plain.double_sided);
    EXPECT_TRUE(s.has_textures());
    // Primitive 1 (the vertices after primitive 0's four) has no normals, and
    // its indices wind clockwise seen from +Z: the computed normals face -Z;
    // it has no texture coordinates either: they are 0.
    ASSERT_EQ(quad.positions.size(), 8u);
    for (size_t v = 4; v < 8; ++v) {
        expect_vec3_near(quad.normals[v], Vec3(0, 0, -1), 1e-6f);
        EXPECT_EQ(quad.uvs[v], Vec2(0.0f));
    }
    EXPECT_EQ(quad.uvs[2], Vec2(1.0f, 0.0f));

    // The texture: 2x2, sampler clamp / mirrored / nearest, sRGB decoded.
    ASSERT_EQ(checker.base_color_texture, 0);
    const Texture& t = s.textures[0];
    EXPECT_EQ(t.width, 2);
    EXPECT_EQ(t.height, 2);
    EXPECT_EQ(t.wrap_s, Wrap::ClampToEdge);
    EXPECT_EQ(t.wrap_t, Wrap::MirroredRepeat);
    EXPECT_EQ(t.filter, Filter::Nearest);
    // Texel (0, 0) is red, (1, 0) green, (0, 1) blue, (1, 1) grey 128 with alpha 128.
    EXPECT_EQ(t.sample({0.25f, 0.25f}), Vec4(1, 0, 0, 1));
    EXPECT_EQ(t.sample({0.75f, 0.25f}), Vec4(0, 1, 0, 1));
    EXPECT_EQ(t.sample({0.25f, 0.75f}), Vec4(0, 0, 1, 1));
    const Vec4 grey = t.sample({0.75f, 0.75f});
    // sRGB 128/255 is linear ((128/255 + 0.055) / 1.055)^2.4 = 0.21586; alpha stays 128/255.
    EXPECT_NEAR(grey.x, 0.21586f, 1e-5f);
    EXPECT_NEAR(grey.w, 128.0f / 255.0f, 1e-6f);

    ASSERT_EQ(s.cameras.size(), 2u);
    const Camera& persp = s.cameras[0];
    EXPECT_EQ(persp.type, Camera::Type::Perspective);
    EXPECT_FLOAT_EQ(persp.yfov, 0.8f);
    EXPECT_FLOAT_EQ(*persp.aspect, 1.5f);
    EXPECT_FLOAT_EQ(persp.znear, 0.1f);
    EXPECT_FLOAT_EQ(persp.zfar, 100.0f);
    expect_vec3_near(persp.position(), Vec3(0, 0, 5), 1e-6f);
    expect_vec3_near(persp.forward(), Vec3(0, 0, -1), 1e-6f);
    const Camera& ortho = s.cameras[1];
    EXPECT_EQ(ortho.type, Camera::Type::Orthographic);
    EXPECT_FLOAT_EQ(ortho.ymag, 2.0f);
    EXPECT_FLOAT_EQ(*ortho.aspect, 1.5f);
    expect_vec3_near(ortho.position(), Vec3(1, 2, 3), 1e-6f);

    ASSERT_EQ(s.lights.size(), 2u);
    const Light& sun = s.lights[0];
    EXPECT_EQ(sun.type, Light::Type::Directional);
    EXPECT_EQ(sun.name, "sun");
    expect_vec3_near(sun.direction, Vec3(0, -1, 0), 1e-6f);  // -Z turned -90 deg about X
    expect_vec3_near(sun.color, Vec3(1.0f, 0.9f, 0.8f), 1e-6f);
    EXPECT_FLOAT_EQ(sun.intensity, 3.0f);
    const Light& bulb = s.lights[1];
    EXPECT_EQ(bulb.type, Light::Type::Point);
    expect_vec3_near(bulb.position, Vec3(1, 2, 3), 1e-6f);
    expect_vec3_near(bulb.to_light(Vec3(1, 2, 0)), Vec3(0, 0, 1), 1e-6f);
}

TEST(Gltf, test02_binary_glb_loads_the_same_scene) {
    // A .glb built from the fixture: the JSON chunk and the buffer as the BIN chunk.
    Scratch scratch;
    nlohmann::json j = nlohmann::json::parse(slurp(kData + "scene.gltf"));
    std::string bin = slurp(kData + "scene.bin");
    j["buffers"][0].erase("uri");
    scratch.copy("checker.png");
    std::string json = j.dump();
    while (json.size() % 4) json += ' ';
    while (bin.size() % 4) bin += '\0';
    auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
    const std::string glb = "glTF" + u32(2) + u32(uint32_t(12 + 8 + json.size() + 8 + bin.size())) +
                            u32(uint32_t(json.size())) + "JSON" + json + u32(uint32_t(bin.size())) + "BIN" +
                            std::string(1, '\0') + bin;
    const std::string path = scratch.write("scene.GLB", glb);
    const Scene s = load_scene(path);  // the extension is matched case-insensitively
    EXPECT_EQ(s.instances.size(), 1u);  // the one node of a mesh of two primitives
    EXPECT_EQ(s.cameras.size(), 2u);
    EXPECT_EQ(s.textures.size(), 1u);
}

TEST(Gltf, test03_malformed_files_name_the_file_and_the_accessor) {
    Scratch scratch;
    scratch.copy("scene.bin");
    scratch.copy("checker.png");
    const nlohmann::json good = nlohmann::json::parse(slurp(kData + "scene.gltf"));
    auto variant = [&](const std::string& name, auto change) {
        nlohmann::json j = good;
        change(j);
        return scratch.write(name, j.dump());
    };
    // Primitive 1 reads the index block holding 812.
    const std::string bad_index = variant("index.gltf", [](nlohmann::json& j) { j["meshes"][0]["primitives"][1]["indices"] = 5; });
    EXPECT_CONTAINS(error_of([&] { load_gltf(bad_index); }),
                    bad_index + ": meshes[0].primitives[1]: index 812 out of range (4 vertices)");
    const std::string bad_count = variant("count.gltf", [](nlohmann::json& j) { j["accessors"][1]["count"] = 5; });
    EXPECT_CONTAINS(error_of([&] { load_gltf(bad_count); }),
                    bad_count + ": meshes[0].primitives[0].attributes.NORMAL (accessors[1]): 5 elements need 60 bytes "
                                "but bufferViews[1] has 48");
    const std::string bad_stride = variant("stride.gltf", [](nlohmann::json& j) { j["bufferViews"][0]["byteStride"] = 8; });
    EXPECT_CONTAINS(error_of([&] { load_gltf(bad_stride); }),
                    bad_stride + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]): byteStride 8 is smaller "
                                 "than an element (12 bytes)");
    const std::string lines = variant("lines.gltf", [](nlohmann::json& j) { j["meshes"][0]["primitives"][1]["mode"] = 1; });
    EXPECT_CONTAINS(error_of([&] { load_gltf(lines); }), lines + ": meshes[0].primitives[1]: mode 1 (lines) is not supported");
    const std::string no_light = variant("light.gltf", [](nlohmann::json& j) {
        j["nodes"][4]["extensions"]["KHR_lights_punctual"]["light"] = 7;
    });
    EXPECT_CONTAINS(error_of([&] { load_gltf(no_light); }), no_light + ": nodes[4]: KHR_lights_punctual light 7 out of range");
    const std::string text = good.dump();
    const std::string truncated = scratch.write("truncated.gltf", text.substr(0, text.size() / 2));
    EXPECT_CONTAINS(error_of([&] { load_gltf(truncated); }), truncated + ": ");
    const std::string no_bin = scratch.write("sub/nobin.gltf", "");
    fs::create_directories(fs::path(no_bin).parent_path());
    scratch.write("sub/nobin.gltf", text);
    EXPECT_CONTAINS(error_of([&] { load_gltf(no_bin); }), no_bin + ": ");
    // A buffer that is a device, not a file (here a link to /dev/zero):
    // refused by name, not read until memory runs out.
    const std::string device = variant("device.gltf", [](nlohmann::json& j) { j["buffers"][0]["uri"] = "zero.bin"; });
    const fs::path zero = fs::path(device).parent_path() / "zero.bin";
    fs::remove(zero);
    fs::create_symlink("/dev/zero", zero);
    EXPECT_CONTAINS(error_of([&] { load_gltf(device); }), "zero.bin: not a regular file");
    // The buffer file, read whole, still loads.
    EXPECT_EQ(load_gltf(variant("same.gltf", [](nlohmann::json&) {})).meshes.size(), load_gltf(kData + "scene.gltf").meshes.size());
}

TEST(Gltf, test04_blender_export_keeps_camera_and_sun_where_blender_put_them) {
    // Built by tests/data/make_blender_fixture.py: a 2 m cube at Blender
    // (0, 0, 1), a UV sphere (16 x 8, r 0.75) at (3, 0, 0.75), a 50 mm camera
    // at (0, -10, 2) looking along +Y, a sun at (0, 0, 5) turned 45 deg about X.
    // Blender (x, y, z) is glTF (x, z, -y).
    const Scene s = load_scene(kData + "blender/blender_scene.gltf");
    ASSERT_EQ(s.instances.size(), 2u);
    // Cube 12 triangles, sphere 16 * 2 caps + 16 * 6 * 2 bands = 224.
    EXPECT_EQ(s.triangle_count(), 12u + 224u);
    Vec3 lo, hi;
    s.bounds(lo, hi);
    expect_vec3_near(lo, Vec3(-1, 0, -1), 1e-5f);
    EXPECT_NEAR(hi.x, 3.75f, 1e-3f);
    EXPECT_NEAR(hi.y, 2.0f, 1e-5f);
    ASSERT_EQ(s.cameras.size(), 1u);
    const Camera& c = s.cameras[0];
    EXPECT_EQ(c.type, Camera::Type::Perspective);
    expect_vec3_near(c.position(), Vec3(0, 2, 10), 1e-5f);
    expect_vec3_near(c.forward(), Vec3(0, 0, -1), 1e-5f);
    // 50 mm on a 36 mm sensor fitted to the 16:9 width: the vertical field is
    // 2 atan((18 / 50) / (16 / 9)).
    EXPECT_NEAR(c.yfov, 2.0f * std::atan(18.0f / 50.0f * 9.0f / 16.0f), 1e-5f);
    ASSERT_EQ(s.lights.size(), 1u);
    const Light& sun = s.lights[0];
    EXPECT_EQ(sun.type, Light::Type::Directional);
    // Blender's sun shines along its -Z; turned 45 deg about X that is
    // (0, sin 45, -cos 45) in Blender, (0, -cos 45, -sin 45) in glTF.
    expect_vec3_near(sun.direction, Vec3(0.0f, -std::sqrt(0.5f), -std::sqrt(0.5f)), 1e-5f);
    for (const Mesh& m : s.meshes)
        for (const Vec3& n : m.normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-4f);
    // Blender's materials: names and base colours. Their Principled Specular
    // (0 on the cube, 1 tinted on the sphere) is exported as
    // KHR_materials_specular, which toonkit does not read: the highlight is
    // the style's, white as in the paper, and the reference scenes set
    // Specular 0 for Blender's own shading while their styles ask for one.
    const Material& matte = s.materials[s.instances[0].material];
    EXPECT_EQ(matte.name, "Matte");
    expect_vec3_near(Vec3(matte.base_color), Vec3(0.2f, 0.4f, 0.8f), 1e-6f);
    EXPECT_EQ(matte.specular_color, Vec3(1.0f));
    const Material& tinted = s.materials[s.instances[1].material];
    EXPECT_EQ(tinted.name, "Tinted");
    expect_vec3_near(Vec3(tinted.base_color), Vec3(0.8f, 0.2f, 0.1f), 1e-6f);
    EXPECT_EQ(tinted.specular_color, Vec3(1.0f));
}

TEST(LoadScene, test01_dispatch_and_errors) {
    EXPECT_EQ(load_scene(kData + "cube.obj").triangle_count(), 12u);
    EXPECT_EQ(load_scene(kData + "tetra_le.ply").triangle_count(), 4u);
    EXPECT_EQ(load_scene(kData + "tetra_ascii.stl").triangle_count(), 4u);
    const std::string missing = kData + "no_such_scene.gltf";
    EXPECT_EQ(error_of([&] { load_scene(missing); }), missing + ": no such file");
    EXPECT_CONTAINS(error_of([&] { load_obj(missing); }), missing + ": cannot open file");
    const std::string unknown = kData + "make_fixtures.py";
    EXPECT_EQ(error_of([&] { load_scene(unknown); }),
              unknown + ": unknown scene format '.py' (toonkit reads .gltf, .glb, .ply, .obj and .stl)");
    Scratch scratch;
    const std::string upper = scratch.write("CUBE.OBJ", slurp(kData + "cube.obj"));
    EXPECT_EQ(load_scene(upper).triangle_count(), 12u);
    // A file with vertices and no faces loads, but has nothing to draw.
    const std::string points = scratch.write("points.obj", "v 0 0 0\nv 1 0 0\n");
    EXPECT_EQ(error_of([&] { load_scene(points).check_renderable(); }), points + ": nothing to draw: the scene has no triangles");
}
