// test_gltf_spec.cpp: valid glTF 2.0 that a loader must take as the
// specification allows it: sparse accessors (with and without a bufferView),
// a buffer without a uri that nothing reads, a data URI in a GLB,
// KHR_mesh_quantization, and an image that is missing or cannot be decoded
// (drawn without it, with a warning naming it); and cameras found by the
// names Blender users know.
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/scene.h"

#include "tests/cpp/support/gltf_builder.h"
#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>

using namespace toonkit;
using toonkit::test_support::error_of;
using toonkit::test_support::GltfBuilder;

namespace {

// Sparse substitution of elements 1 and 2 of a three-element VEC3 accessor.
void make_sparse(GltfBuilder& g, int accessor, bool keep_view) {
    const uint16_t indices[2] = {1, 2};
    const float values[6] = {5, 0, 0, 0, 5, 0};
    const int i = g.accessor_bytes(indices, sizeof indices, 5123, "SCALAR", 2);
    const int v = g.accessor_bytes(values, sizeof values, 5126, "VEC3", 2);
    nlohmann::json& a = g.j["accessors"][accessor];
    a["sparse"] = {{"count", 2},
                   {"indices", {{"bufferView", g.j["accessors"][i]["bufferView"]}, {"componentType", 5123}}},
                   {"values", {{"bufferView", g.j["accessors"][v]["bufferView"]}}}};
    if (!keep_view) a.erase("bufferView");
}

}  // namespace

TEST(GltfSpec, test01_sparse_accessors_with_and_without_a_buffer_view) {
    for (const bool keep_view : {true, false}) {
        GltfBuilder g;
        const int mesh = g.triangle_mesh();
        g.node({{"mesh", mesh}});
        make_sparse(g, 0, keep_view);  // accessor 0: the positions
        const Scene s = load_gltf(g.write(keep_view ? "sparse_view.gltf" : "sparse_zeros.gltf"));
        const Mesh& m = s.meshes[0];
        ASSERT_EQ(m.positions.size(), 3u);
        // Element 0 from the view (0, 0, 0) or zeros; 1 and 2 from the sparse values.
        EXPECT_EQ(m.positions[0], Vec3(0, 0, 0));
        EXPECT_EQ(m.positions[1], Vec3(5, 0, 0));
        EXPECT_EQ(m.positions[2], Vec3(0, 5, 0));
    }
}

TEST(GltfSpec, test02_bad_sparse_indices_are_named) {
    GltfBuilder g;
    g.node({{"mesh", g.triangle_mesh()}});
    make_sparse(g, 0, true);
    g.j["accessors"][0]["sparse"]["count"] = 4;
    const std::string path = g.write("sparse_count.gltf");
    EXPECT_EQ(error_of([&] { load_gltf(path); }),
              path + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]).sparse: count 4 is more than the "
                     "accessor's 3 elements");
    GltfBuilder h;
    h.node({{"mesh", h.triangle_mesh()}});
    const uint16_t indices[2] = {2, 1};  // not increasing
    const float values[6] = {};
    const int i = h.accessor_bytes(indices, sizeof indices, 5123, "SCALAR", 2);
    const int v = h.accessor_bytes(values, sizeof values, 5126, "VEC3", 2);
    h.j["accessors"][0]["sparse"] = {{"count", 2},
                                     {"indices", {{"bufferView", h.j["accessors"][i]["bufferView"]}, {"componentType", 5123}}},
                                     {"values", {{"bufferView", h.j["accessors"][v]["bufferView"]}}}};
    const std::string order = h.write("sparse_order.gltf");
    EXPECT_EQ(error_of([&] { load_gltf(order); }),
              order + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]).sparse.indices: index 1 at 1 does "
                      "not increase");
}

TEST(GltfSpec, test03_an_unread_buffer_without_uri_and_a_data_uri_in_a_glb) {
    GltfBuilder g;
    g.node({{"mesh", g.triangle_mesh()}});
    const std::string path = g.write("with_data.gltf");
    nlohmann::json j = nlohmann::json::parse(std::ifstream(path));
    j["buffers"].push_back({{"byteLength", 64}});  // no uri, and no view reads it
    const std::string unread = (std::filesystem::path(path).parent_path() / "unread_buffer.gltf").string();
    std::ofstream(unread) << j.dump();
    EXPECT_EQ(load_gltf(unread).triangle_count(), 1u);
    // A buffer without uri that a view does read stays an error.
    j["bufferViews"][0]["buffer"] = 1;
    const std::string read = (std::filesystem::path(path).parent_path() / "read_buffer.gltf").string();
    std::ofstream(read) << j.dump();
    EXPECT_NE(error_of([&] { load_gltf(read); }).find(read + ": "), std::string::npos);

    GltfBuilder b;
    b.node({{"mesh", b.triangle_mesh()}});
    EXPECT_EQ(load_gltf(b.write("data_uri.glb")).triangle_count(), 1u);
}

TEST(GltfSpec, test04_mesh_quantization_integers_for_positions_normals_and_uvs) {
    GltfBuilder g;
    g.j["extensionsUsed"] = {"KHR_mesh_quantization"};
    g.j["extensionsRequired"] = {"KHR_mesh_quantization"};
    const uint16_t positions[12] = {0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0};  // VEC3 padded to 8 bytes per element
    const int8_t normals[12] = {0, 0, 127, 0, 0, 0, 127, 0, 0, 0, -128, 0};
    const uint8_t uvs[6] = {0, 0, 255, 0, 0, 255};
    const int p = g.accessor_bytes(positions, sizeof positions, 5123, "VEC3", 3);
    g.j["bufferViews"][g.j["accessors"][p]["bufferView"].get<int>()]["byteStride"] = 8;
    const int n = g.accessor_bytes(normals, sizeof normals, 5120, "VEC3", 3, true);
    g.j["bufferViews"][g.j["accessors"][n]["bufferView"].get<int>()]["byteStride"] = 4;
    const int t = g.accessor_bytes(uvs, sizeof uvs, 5121, "VEC2", 3, true);
    g.j["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", p}, {"NORMAL", n}, {"TEXCOORD_0", t}}}}}}}};
    g.node({{"mesh", 0}, {"scale", {0.5, 0.5, 0.5}}});  // the dequantizing transform
    const Scene s = load_gltf(g.write("quantized.gltf"));
    const Mesh& m = s.meshes[0];
    EXPECT_EQ(m.positions[1], Vec3(2, 0, 0));  // integers as they are (not normalized)
    EXPECT_EQ(m.positions[2], Vec3(0, 2, 0));
    EXPECT_EQ(m.normals[0], Vec3(0, 0, 1));    // normalized signed: 127 -> 1
    EXPECT_EQ(m.normals[2], Vec3(0, 0, -1));   // -128 -> -1 (clamped)
    EXPECT_EQ(m.uvs[1], Vec2(1, 0));
    // Without the extension, integer positions stay refused.
    g.j.erase("extensionsUsed");
    g.j.erase("extensionsRequired");
    const std::string plain = g.write("unquantized.gltf");
    EXPECT_NE(error_of([&] { load_gltf(plain); }).find("componentType 5123 (UNSIGNED_SHORT) is not allowed here"),
              std::string::npos);
}

TEST(GltfSpec, test05_a_missing_or_broken_image_is_drawn_without_with_a_warning) {
    GltfBuilder g;
    g.node({{"mesh", g.triangle_mesh(nlohmann::json{{"material", 0}})}});
    g.j["images"] = {{{"uri", "missing.png"}}, {{"uri", "broken.png"}}};
    g.j["textures"] = {{{"source", 0}}, {{"source", 1}}};
    g.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", {1, 0, 0, 1}}}}}};
    const std::string path = g.write("missing_image.gltf");
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    std::filesystem::remove(dir / "missing.png");
    const Scene s = load_gltf(path);
    EXPECT_EQ(s.materials[0].base_color_texture, -1);
    EXPECT_EQ(s.materials[0].base_color, Vec4(1, 0, 0, 1));
    ASSERT_EQ(s.warnings.size(), 1u);
    EXPECT_EQ(s.warnings[0], path + ": images[0]: 'missing.png' not found (looked for " + (dir / "missing.png").string() +
                                 "); rendering without it");
    g.j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 1;
    const std::string broken_path = g.write("broken_image.gltf");
    std::ofstream(dir / "broken.png") << "not a png";
    const Scene b = load_gltf(broken_path);
    ASSERT_EQ(b.warnings.size(), 1u);
    EXPECT_EQ(b.warnings[0], broken_path + ": images[1]: 'broken.png' could not be decoded; rendering without it");
}

TEST(GltfSpec, test06_a_camera_is_found_by_its_node_name_as_blender_users_know_it) {
    GltfBuilder g;
    g.node({{"mesh", g.triangle_mesh()}});
    g.j["cameras"] = {{{"name", "Camera"}, {"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}},
                      {{"name", "Camera.001"}, {"type", "perspective"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.1}}}}};
    g.node({{"name", "MainCam"}, {"camera", 0}, {"translation", {0, 0, 5}}});
    g.node({{"name", "SideCam"}, {"camera", 1}, {"translation", {5, 0, 0}}});
    const std::string path = g.write("camera_names.gltf");
    const Scene s = load_gltf(path);
    EXPECT_FLOAT_EQ(choose_camera(s, "SideCam", 1.0f).yfov, 0.5f);   // the node's name
    EXPECT_FLOAT_EQ(choose_camera(s, "Camera.001", 1.0f).yfov, 0.5f);  // the camera's own
    EXPECT_EQ(error_of([&] { choose_camera(s, "Top", 1.0f); }),
              path + ": no camera named 'Top' (cameras: 'Camera' (node 'MainCam'), 'Camera.001' (node 'SideCam'))");
}

TEST(GltfSpec, test07_a_spot_light_is_a_point_light_with_a_warning) {
    GltfBuilder g;
    g.node({{"mesh", g.triangle_mesh()}});
    g.j["extensionsUsed"] = {"KHR_lights_punctual"};
    g.j["extensions"]["KHR_lights_punctual"]["lights"] = {
        {{"name", "Key"}, {"type", "spot"}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.7853981634}}}},
        {{"name", "Fill"}, {"type", "point"}}};
    g.node({{"name", "KeyNode"}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}, {"translation", {0, 2, 0}}});
    g.node({{"name", "FillNode"}, {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
    const std::string path = g.write("spot.gltf");
    const Scene s = load_gltf(path);
    ASSERT_EQ(s.lights.size(), 2u);
    EXPECT_EQ(s.lights[0].type, Light::Type::Point);
    EXPECT_FLOAT_EQ(s.lights[0].position.y, 2.0f);
    ASSERT_EQ(s.warnings.size(), 1u);  // the point light is not warned about
    EXPECT_EQ(s.warnings[0], path + ": KHR_lights_punctual.lights[0] 'Key': a spot light is lit as a point light: "
                                    "its cone (outer angle 45 degrees) is not drawn");
}
