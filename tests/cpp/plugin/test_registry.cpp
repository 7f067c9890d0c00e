// The plugin boundary: loading, the ABI check and every refusal's exact
// text, exceptions kept on the plugin's side, discovery through
// TOONKIT_PLUGIN_PATH.
#include "toonkit/error.h"
#include "toonkit/plugin_host.h"
#include "toonkit/registry.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

namespace fs = std::filesystem;
using namespace toonkit;
using toonkit::test_support::error_of;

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
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("wrong_abi");
    EXPECT_EQ(error_of([&] { r.load_path(path); }),
              path + ": plugin ABI version 999, expected " + std::to_string(kPluginAbiVersion) +
                  " (rebuild the plugin against this toonkit)");
}

TEST(Registry, test02_refuses_a_library_that_is_not_a_plugin) {
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("not_a_plugin");
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(path + ": not a toonkit plugin (no toonkit_plugin_abi_version symbol: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;  // dlerror() passed on
}

TEST(Registry, test03_refuses_a_missing_entry_point_passing_dlerror_on) {
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("missing_entry");
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(path + ": missing entry point toonkit_plugin_entry: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("toonkit_plugin_entry"), std::string::npos);
    EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;
}

TEST(Registry, test04_refuses_a_file_that_is_not_a_library) {
    Registry r(Registry::Discovery::LoadedOnly);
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
    Registry r(Registry::Discovery::LoadedOnly);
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
    Registry r(Registry::Discovery::LoadedOnly);
    const PluginHandle& h = r.load_path(plugin_file("throwing_edge"));
    EXPECT_EQ(h.info().kind, PluginKind::Edge);
    EXPECT_EQ(h.reads(default_params(h.info().params)), ChannelSet{"Z"});
    auto instance = h.create(default_params(h.info().params));
    Scene scene;
    Camera camera;
    GBuffer gbuffer(4, 4);
    RasterStats raster;
    PassReport report;
    RenderContext ctx{scene, camera, make_frame_view(gbuffer, raster), 4, 4, 1, &report};
    Plane out(4, 4);
    for (int attempt = 0; attempt < 2; ++attempt)
        EXPECT_EQ(error_of([&] { instance->detect(ctx, Rect{0, 0, 4, 4}, out); }),
                  "plugin 'test_throwing_edge': detect failed: deliberate failure in detect");
}

TEST(Registry, test08_unknown_names_get_a_did_you_mean) {
    Registry r(Registry::Discovery::LoadedOnly);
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

TEST(Registry, test11_refuses_a_plugin_without_the_abi_table) {
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("missing_abi_table");
    const std::string msg = error_of([&] { r.load_path(path); });
    EXPECT_EQ(msg.rfind(path + ": missing entry point toonkit_plugin_abi: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("undefined symbol"), std::string::npos) << msg;
}

namespace {

// The refusal of a plugin built another way: what it found and what this
// build expected, for each value that differs.
std::string toolchain_refusal(const std::string& path, const std::string& mismatches) {
    return path + ": built with another toolchain or SDK: " + mismatches +
           " (rebuild the plugin with the compiler and flags toonkit was built with)";
}

std::string found_expected(const char* name, uint32_t found, uint32_t expected) {
    return std::string(name) + " " + std::to_string(found) + ", expected " + std::to_string(expected);
}

}  // namespace

TEST(Registry, test12_refuses_another_cxx_abi_version) {
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("other_gxx_abi");
    // -fabi-version=11 is __GXX_ABI_VERSION 1011; the structures keep their sizes.
    EXPECT_EQ(error_of([&] { r.load_path(path); }),
              toolchain_refusal(path, found_expected("__GXX_ABI_VERSION", 1011, __GXX_ABI_VERSION)));
}

TEST(Registry, test13_refuses_the_other_standard_library_abi) {
    Registry r(Registry::Discovery::LoadedOnly);
    const std::string path = plugin_file("other_cxx11_abi");
    const std::string msg = error_of([&] { r.load_path(path); });
    // The old std::string is smaller, so every structure holding one differs too.
    EXPECT_EQ(msg.rfind(path + ": built with another toolchain or SDK: _GLIBCXX_USE_CXX11_ABI 0, expected 1; ", 0), 0u)
        << msg;
    EXPECT_NE(msg.find("sizeof(std::string) 8, expected 32"), std::string::npos) << msg;
    EXPECT_NE(msg.find("sizeof(PluginInfo) "), std::string::npos) << msg;
}

TEST(Registry, test14_refuses_each_boundary_structure_of_another_size) {
    const PluginAbi host = plugin_abi_of_this_build();
    const std::pair<const char*, uint32_t PluginAbi::*> sizes[] = {
        {"render_context", &PluginAbi::sizeof_render_context}, {"frame_view", &PluginAbi::sizeof_frame_view},
        {"plugin_info", &PluginAbi::sizeof_plugin_info},       {"plugin_entry", &PluginAbi::sizeof_plugin_entry},
        {"param_spec", &PluginAbi::sizeof_param_spec},         {"params", &PluginAbi::sizeof_params},
        {"plane", &PluginAbi::sizeof_plane},                   {"image_rgba", &PluginAbi::sizeof_image_rgba},
        {"polyline", &PluginAbi::sizeof_polyline},             {"pass_report", &PluginAbi::sizeof_pass_report},
    };
    const std::map<std::string, std::string> type_of = {
        {"render_context", "RenderContext"}, {"frame_view", "FrameView"}, {"plugin_info", "PluginInfo"},
        {"plugin_entry", "PluginEntry"},     {"param_spec", "ParamSpec"}, {"params", "Params"},
        {"plane", "Plane"},                  {"image_rgba", "ImageRGBA"}, {"polyline", "Polyline"},
        {"pass_report", "PassReport"},
    };
    for (const auto& [name, field] : sizes) {
        Registry r(Registry::Discovery::LoadedOnly);
        const std::string path = plugin_file(std::string("other_sizeof_") + name);
        const std::string what = "sizeof(" + type_of.at(name) + ")";
        EXPECT_EQ(error_of([&] { r.load_path(path); }),
                  toolchain_refusal(path, found_expected(what.c_str(), host.*field + 8, host.*field)))
            << name;
        EXPECT_TRUE(r.list().empty()) << name;
    }
}

namespace {

// A plugin made in-process, as Python's are.
class AddedHandle final : public PluginHandle {
public:
    AddedHandle(const std::string& name, const std::string& doc) {
        m_info.name = name;
        m_info.kind = PluginKind::Edge;
        m_info.doc = doc;
    }
    const PluginInfo& info() const override { return m_info; }
    const std::string& path() const override { return m_path; }
    ChannelSet reads(const Params&) const override { return {"Z"}; }
    std::unique_ptr<PluginInstance> create(const Params&) const override { return nullptr; }

private:
    PluginInfo m_info;
    std::string m_path = "<added>";
};

}  // namespace

TEST(Registry, test15_an_added_plugin_replaces_an_added_one_but_never_a_library) {
    Registry r(Registry::Discovery::LoadedOnly);
    bool replaced = true;
    const PluginHandle& first = r.add(std::make_shared<AddedHandle>("mine", "first"), Registry::Replace::Added, &replaced);
    EXPECT_FALSE(replaced);
    // Without Replace::Added the name stays taken.
    EXPECT_EQ(error_of([&] { r.add(std::make_shared<AddedHandle>("mine", "again")); }),
              "two plugins named 'mine': <added> and <added>");
    const PluginHandle& second = r.add(std::make_shared<AddedHandle>("mine", "second"), Registry::Replace::Added, &replaced);
    EXPECT_TRUE(replaced);
    EXPECT_EQ(r.find("mine"), &second);
    EXPECT_EQ(r.list().size(), 1u);
    // The replaced handle is still alive: a render that began with it may hold it.
    EXPECT_EQ(first.info().doc, "first");
    // A library's name is not taken over.
    const std::string a = plugin_file("duplicate_a");
    r.load_path(a);
    EXPECT_EQ(error_of([&] { r.add(std::make_shared<AddedHandle>("test_duplicate", "x"), Registry::Replace::Added); }),
              "two plugins named 'test_duplicate': " + a + " and <added>");
    EXPECT_EQ(r.find("test_duplicate")->path(), a);
}
