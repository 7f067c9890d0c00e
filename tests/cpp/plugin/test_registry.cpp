// The plugin boundary: loading, the ABI check and every refusal's exact
// text, exceptions kept on the plugin's side, discovery through
// TOONKIT_PLUGIN_PATH.
#include "toonkit/error.h"
#include "toonkit/plugin_host.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include <unistd.h>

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

namespace {

// The files of `folder` this process has mapped (/proc/self/maps): which
// plugin libraries were opened, whatever the registry says of itself.
std::set<std::string> mapped_files_in(const fs::path& folder) {
    std::set<std::string> out;
    std::ifstream maps("/proc/self/maps");
    for (std::string line; std::getline(maps, line);) {
        const size_t slash = line.find('/');
        if (slash == std::string::npos) continue;
        const fs::path file = line.substr(slash);
        if (file.parent_path() == folder) out.insert(file.filename().string());
    }
    return out;
}

size_t plugin_files_in(const fs::path& folder) {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(folder))
        n += e.path().filename().string().rfind("toonkit_", 0) == 0 && e.path().extension() == ".so";
    return n;
}

// A copy of a test plugin under another file name, in a folder of its own.
struct CopiedPlugin {
    CopiedPlugin(const std::string& from, const std::string& file_name)
        : dir(fs::temp_directory_path() / ("toonkit_test_registry_" + std::to_string(getpid()))),
          path((fs::create_directories(dir), fs::weakly_canonical(dir / file_name).string())) {
        fs::copy_file(from, path, fs::copy_options::overwrite_existing);
    }
    ~CopiedPlugin() { fs::remove_all(dir); }
    fs::path dir;
    std::string path;
};

}  // namespace

TEST(Registry, test16_a_style_loads_the_plugins_it_names_and_a_listing_all) {
    const fs::path builtin = fs::weakly_canonical(Registry::builtin_folder());
    // ctest runs each test in a process of its own (gtest_discover_tests),
    // which has opened no plugin yet.
    ASSERT_TRUE(mapped_files_in(builtin).empty()) << "run this test alone: --gtest_filter=Registry.test16*";
    Registry r;
    Style::parse(R"({"shader": {"plugin": "flat"}, "edges": []})", "flat.json", r);
    EXPECT_EQ(mapped_files_in(builtin), std::set<std::string>{"toonkit_flat.so"});
    Style::parse(R"({"shader": {"plugin": "toon"},
                     "edges": [{"plugin": "silhouette"}, {"plugin": "crease"}, {"plugin": "border"}]})",
                 "object_lines.json", r);
    EXPECT_EQ(mapped_files_in(builtin),
              (std::set<std::string>{"toonkit_border.so", "toonkit_crease.so", "toonkit_flat.so", "toonkit_silhouette.so",
                                     "toonkit_toon.so"}));
    EXPECT_EQ(r.find("crease")->path(), (builtin / "toonkit_crease.so").string());
    // A listing is of every plugin there is, and opens them all.
    EXPECT_EQ(r.list().size(), plugin_files_in(builtin));
    EXPECT_EQ(mapped_files_in(builtin).size(), plugin_files_in(builtin));
    EXPECT_TRUE(r.scan_errors().empty());
}

TEST(Registry, test17_a_file_named_after_another_plugin_than_it_holds_is_named_in_the_error) {
    const CopiedPlugin copy(plugin_file("duplicate_a"), "toonkit_renamed.so");
    EnvGuard env(copy.dir.string());
    Registry r;
    const std::string msg = error_of([&] { r.get("renamed", "style.json: edges[0].plugin"); });
    EXPECT_EQ(msg.rfind("style.json: edges[0].plugin: unknown plugin 'renamed'", 0), 0u) << msg;
    EXPECT_NE(msg.find("; " + copy.path +
                       " holds plugin 'test_duplicate', not 'renamed' (a plugin file is named toonkit_<plugin name>.so)"),
              std::string::npos)
        << msg;
    // Under its own name it is a plugin like any other (the full scan found it).
    ASSERT_NE(r.find("test_duplicate"), nullptr);
    EXPECT_EQ(r.find("test_duplicate")->path(), copy.path);
    EXPECT_TRUE(r.scan_errors().empty());
}

TEST(Registry, test18_the_file_named_after_a_plugin_wins_whichever_was_met_first) {
    // The same plugin twice: as toonkit_duplicate_a.so in the first folder
    // of the path, as toonkit_test_duplicate.so in the second.
    const CopiedPlugin named(plugin_file("duplicate_a"), "toonkit_test_duplicate.so");
    EnvGuard env(fs::path(plugin_file("duplicate_a")).parent_path().string() + ":" + named.dir.string());
    const std::vector<std::string> duplicate{"two plugins named 'test_duplicate': " + named.path + " and " +
                                             plugin_file("duplicate_a")};
    Registry by_name;  // opens the named file alone, then scans for the listing
    ASSERT_NE(by_name.find("test_duplicate"), nullptr);
    EXPECT_EQ(by_name.find("test_duplicate")->path(), named.path);
    EXPECT_EQ(by_name.scan_errors(), duplicate);
    EXPECT_EQ(by_name.find("test_duplicate")->path(), named.path);
    Registry scanned;  // scans first, meeting the other file first
    scanned.scan();
    EXPECT_EQ(scanned.find("test_duplicate")->path(), named.path);
    EXPECT_EQ(scanned.scan_errors(), duplicate);
}
