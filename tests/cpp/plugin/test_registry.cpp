// The plugin boundary: loading, the ABI check and every refusal's exact
// text, exceptions kept on the plugin's side, discovery through
// TOONKIT_PLUGIN_PATH.
#include "toonkit/error.h"
#include "toonkit/registry.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace toonkit;
using toonkit::testing::error_of;

namespace {

std::string plugin_file(const std::string& name) {
    return fs::weakly_canonical(fs::path(TOONKIT_TEST_PLUGIN_DIR) / name / ("toonkit_" + name + ".so")).string();
}

struct EnvGuard {
    explicit EnvGuard(const std::string& value) { setenv("TOONKIT_PLUGIN_PATH", value.c_str(), 1); }
    ~EnvGuard() { unsetenv("TOONKIT_PLUGIN_PATH"); }
};

}  // namespace

TEST(Registry, test01_refuses_another_abi_version_naming_file_found_and_expected) {
    Registry r(false);
    const std::string path = plugin_file("wrong_abi");
    EXPECT_EQ(error_of([&] { r.load_path(path); }),
              path + ": plugin ABI version 999, expected " + std::to_string(kPluginAbiVersion) +
                  " (rebuild the plugin against this toonkit)");
}

TEST(Registry, test02_refuses_a_library_that_is_not_a_plugin) {
    Registry r(false);
    const std::string path = plugin_file("not_a_plugin");
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(path + ": not a toonkit plugin (no toonkit_plugin_abi_version symbol: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;  // dlerror() passed on
}

TEST(Registry, test03_refuses_a_missing_entry_point_passing_dlerror_on) {
    Registry r(false);
    const std::string path = plugin_file("missing_entry");
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(path + ": missing entry point toonkit_plugin_entry: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("toonkit_plugin_entry"), std::string::npos);
    EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;
}

TEST(Registry, test04_refuses_a_file_that_is_not_a_library) {
    Registry r(false);
    const fs::path dir = fs::temp_directory_path() / "toonkit_test_registry";
    fs::create_directories(dir);
    const std::string path = (dir / "toonkit_text.so").string();
    std::ofstream(path) << "this is not an ELF file\n";
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(fs::weakly_canonical(path).string() + ": not a loadable library: ", 0), 0u) << msg;
    EXPECT_EQ(error_of([&] { r.load_path((dir / "absent.so").string()); }),
              fs::weakly_canonical(dir / "absent.so").string() + ": no such plugin file");
    fs::remove_all(dir);
}

TEST(Registry, test05_two_plugins_of_one_name_name_both_paths) {
    Registry r(false);
    const std::string a = plugin_file("duplicate_a"), b = plugin_file("duplicate_b");
    EXPECT_EQ(r.load_path(a).info().name, "test_duplicate");
    EXPECT_EQ(error_of([&] { r.load_path(b); }), "two plugins named 'test_duplicate': " + a + " and " + b);
    // Loading the same file again is not a duplicate.
    EXPECT_EQ(&r.load_path(a), r.find("test_duplicate"));
}

TEST(Registry, test06_scan_reports_refusals_and_keeps_going) {
    EnvGuard env(fs::path(plugin_file("wrong_abi")).parent_path().string() + ":" +
                 fs::path(plugin_file("duplicate_a")).parent_path().string() + ":" +
                 fs::path(plugin_file("duplicate_b")).parent_path().string() + "::/no/such/folder");
    Registry r;
    ASSERT_NE(r.find("test_duplicate"), nullptr);
    EXPECT_EQ(r.find("test_duplicate")->path(), plugin_file("duplicate_a"));  // first on the path wins
    const auto errors = r.scan_errors();
    ASSERT_EQ(errors.size(), 2u);
    EXPECT_NE(errors[0].find("plugin ABI version 999"), std::string::npos) << errors[0];
    EXPECT_EQ(errors[1], "two plugins named 'test_duplicate': " + plugin_file("duplicate_a") + " and " +
                             plugin_file("duplicate_b"));
}

TEST(Registry, test07_an_exception_in_a_plugin_becomes_an_error_naming_it_and_the_host_goes_on) {
    Registry r(false);
    const PluginHandle& h = r.load_path(plugin_file("throwing_edge"));
    EXPECT_EQ(h.info().kind, PluginKind::Edge);
    EXPECT_EQ(h.reads(default_params(h.info().params)), ChannelSet{"Z"});
    auto instance = h.create(default_params(h.info().params));
    Scene scene;
    Camera camera;
    GBuffer gbuffer(4, 4);
    RasterStats raster;
    PassReport report;
    RenderContext ctx{scene, camera, gbuffer, raster, 4, 4, 1, &report};
    Plane out(4, 4);
    for (int attempt = 0; attempt < 2; ++attempt)
        EXPECT_EQ(error_of([&] { instance->detect(ctx, Rect{0, 0, 4, 4}, out); }),
                  "plugin 'test_throwing_edge': detect failed: deliberate failure in detect");
}

TEST(Registry, test08_unknown_names_get_a_did_you_mean) {
    Registry r(false);
    r.load_path(plugin_file("throwing_edge"));
    const std::string msg = error_of([&] { r.get("test_throwing_edg", "style.json: edges[0].plugin"); });
    EXPECT_EQ(msg.rfind("style.json: edges[0].plugin: unknown plugin 'test_throwing_edg' (did you mean "
                        "'test_throwing_edge'?); known: ",
                        0),
              0u)
        << msg;
}

TEST(Registry, test09_builtin_folder_sits_next_to_libtoonkit) {
    const fs::path folder = Registry::builtin_folder();
    EXPECT_EQ(folder.filename(), "plugins");
    EXPECT_EQ(folder.parent_path().filename(), "toonkit");
    EXPECT_TRUE(fs::exists(folder.parent_path().parent_path() / "libtoonkit.so"));
}

TEST(Registry, test10_close_matches) {
    EXPECT_EQ(close_matches("sobl", {"sobel", "contour", "toon"}), std::vector<std::string>{"sobel"});
    EXPECT_EQ(close_matches("kp", {"kp", "size"}), std::vector<std::string>{"kp"});
    EXPECT_TRUE(close_matches("zzzzzz", {"sobel", "contour"}).empty());
}
