// glTF accessors that tinygltf accepts but that do not fit their buffer:
// counts, strides and offsets are unsigned 64-bit numbers in the file, so a
// bound computed as a sum or a product can wrap around and pass. Each must be
// refused with a message naming the file, the mesh attribute and the accessor
// (the loader reads nothing before that). The same files are fuzz_gltf
// regression inputs (fuzz/regressions/fuzz_gltf/accessor_*.gltf), which the
// replay runs under ASan; here the message is held too.
#include "stress_util.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

using namespace stress;
namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(TOONKIT_SOURCE_DIR) + "/tests/data/";

class GltfAccessors : public ::testing::Test {
protected:
    void SetUp() override {
        m_dir = fs::path(TOONKIT_BINARY_DIR) / "stress_gltf_accessors" /
                ::testing::UnitTest::GetInstance()->current_test_info()->name();
        fs::create_directories(m_dir);
        fs::copy_file(kData + "scene.bin", m_dir / "scene.bin", fs::copy_options::overwrite_existing);
        fs::copy_file(kData + "checker.png", m_dir / "checker.png", fs::copy_options::overwrite_existing);
        std::ifstream in(kData + "scene.gltf");
        std::stringstream text;
        text << in.rdbuf();
        m_good = nlohmann::json::parse(text.str());
    }

    // scene.gltf with `change` applied, written next to its buffer.
    template <typename F>
    std::string variant(const std::string& name, F change) const {
        nlohmann::json j = m_good;
        change(j);
        const std::string path = (m_dir / name).string();
        std::ofstream(path) << j.dump();
        return path;
    }

    fs::path m_dir;
    nlohmann::json m_good;
};

// scene.gltf: accessor 0 is POSITION (VEC3 float, 12 bytes) in bufferView 0
// (48 bytes at offset 0 of the 160-byte buffer); accessor 3 is primitive 0's
// indices (6 unsigned shorts) in bufferView 3 (12 bytes at offset 128).

TEST_F(GltfAccessors, test01_count_whose_byte_size_wraps_is_refused) {
    // 12 * 2^62 is 3 * 2^64: wrapped, the span would be 12 bytes.
    const std::string path = variant("count.gltf", [](nlohmann::json& j) { j["accessors"][0]["count"] = (1ull << 62) + 1; });
    EXPECT_EQ(error_of([&] { load_scene(path); }),
              path + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]): 4611686018427387905 elements "
                     "need over 2^64 bytes but bufferViews[0] has 48");
}

TEST_F(GltfAccessors, test02_largest_count_is_refused) {
    const std::string path =
        variant("count_max.gltf", [](nlohmann::json& j) { j["accessors"][0]["count"] = ~0ull; });
    EXPECT_EQ(error_of([&] { load_scene(path); }),
              path + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]): 18446744073709551615 elements "
                     "need over 2^64 bytes but bufferViews[0] has 48");
}

TEST_F(GltfAccessors, test03_accessor_offset_that_wraps_is_refused) {
    // 2^64 - 4 + 6 * 2 would wrap to 8, inside the 12-byte view.
    const std::string path =
        variant("offset.gltf", [](nlohmann::json& j) { j["accessors"][3]["byteOffset"] = ~0ull - 3; });
    EXPECT_EQ(error_of([&] { load_scene(path); }),
              path + ": meshes[0].primitives[0].indices (accessors[3]): 6 elements need over 2^64 bytes but "
                     "bufferViews[3] has 12");
}

TEST_F(GltfAccessors, test04_view_offset_that_wraps_is_refused) {
    // 2^64 - 16 + 48 would wrap to 32, inside the 160-byte buffer.
    const std::string path =
        variant("view.gltf", [](nlohmann::json& j) { j["bufferViews"][0]["byteOffset"] = ~0ull - 15; });
    EXPECT_EQ(error_of([&] { load_scene(path); }),
              path + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]): bufferViews[0] (offset "
                     "18446744073709551600, 48 bytes) ends past the end of its buffer (160 bytes)");
}

TEST_F(GltfAccessors, test05_an_accessor_without_view_is_zeros_up_to_a_bound) {
    // Zeros cost no bytes of the file: without the bound 2^40 vertices would
    // be allocated. Within it they are read as the specification says.
    const std::string path = variant("noview.gltf", [](nlohmann::json& j) {
        j["accessors"][0].erase("bufferView");
        j["accessors"][0]["count"] = 1ull << 40;
    });
    EXPECT_EQ(error_of([&] { load_scene(path); }),
              path + ": meshes[0].primitives[0].attributes.POSITION (accessors[0]): 1099511627776 elements without "
                     "a bufferView (zeros) is more than toonkit makes (256 MB)");
    const std::string zeros = variant("noview_zeros.gltf", [](nlohmann::json& j) {
        j["accessors"][1].erase("bufferView");  // the normals: zeros, then computed
    });
    const Scene s = load_scene(zeros);
    ASSERT_FALSE(s.meshes.empty());
    for (const Vec3& n : s.meshes[0].normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
}

TEST_F(GltfAccessors, test06_wrong_type_and_component_type_are_named) {
    const std::string type = variant("type.gltf", [](nlohmann::json& j) { j["accessors"][1]["type"] = "VEC4"; });
    EXPECT_EQ(error_of([&] { load_scene(type); }),
              type + ": meshes[0].primitives[0].attributes.NORMAL (accessors[1]): type VEC4, expected VEC3");
    const std::string component =
        variant("component.gltf", [](nlohmann::json& j) { j["accessors"][3]["componentType"] = 5126; });
    EXPECT_EQ(error_of([&] { load_scene(component); }),
              component + ": meshes[0].primitives[0].indices (accessors[3]): componentType 5126 (FLOAT) is not "
                          "allowed here (5121 (UNSIGNED_BYTE), 5123 (UNSIGNED_SHORT), 5125 (UNSIGNED_INT))");
}

TEST_F(GltfAccessors, test07_largest_count_that_fits_is_read) {
    // The bound is exact: the last element may end on the view's last byte.
    const std::string path = variant("fits.gltf", [](nlohmann::json& j) {
        j["accessors"][3]["byteOffset"] = 6;
        j["accessors"][3]["count"] = 3;  // bytes 6..11 of the 12
        j["meshes"][0]["primitives"].erase(1);
    });
    const Scene s = load_scene(path);
    ASSERT_EQ(s.meshes.size(), 1u);
    EXPECT_EQ(s.meshes[0].indices.size(), 3u);
    const std::string over = variant("over.gltf", [](nlohmann::json& j) {
        j["accessors"][3]["byteOffset"] = 8;
        j["accessors"][3]["count"] = 3;  // would end at byte 14 of 12
    });
    EXPECT_EQ(error_of([&] { load_scene(over); }),
              over + ": meshes[0].primitives[0].indices (accessors[3]): 3 elements need 14 bytes but bufferViews[3] has 12");
}

}  // namespace
