// The plugin SDK: toonkit/plugin.h alone is what a plugin compiles against.
// It is included first and alone here, so the guard below sees only what it
// brings in (sdk_includes.cmake checks the rest on the preprocessed output:
// no toonkit/raster.h, nothing of core/src). Then the frame view's typed
// accessors, and the output kind that follows from a plugin's base class.
#include "toonkit/plugin.h"

#if defined(_SYS_MMAN_H)
#error "toonkit/plugin.h brings in <sys/mman.h>; plugins must not see the allocator's system calls"
#endif

#include "toonkit/error.h"

#include <gtest/gtest.h>

#include <functional>

using namespace toonkit;

namespace {

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

GBuffer frame_of(std::initializer_list<const char*> groups) {
    GBuffer g(4, 3);
    for (const char* group : groups) g.add_group(group);
    return g;
}

PluginInfo named(const char* name) {
    PluginInfo info;
    info.name = name;
    return info;
}

struct SomeDetector final : EdgeDetector {
    static PluginInfo info() { return named("detector"); }
    void detect(const RenderContext&, const Rect&, Plane&) const override {}
};
struct SomeGenerator final : LineGenerator {
    static PluginInfo info() { return named("generator"); }
    void lines(const RenderContext&, std::vector<Polyline>&) const override {}
};
struct SomeShader final : Shader {
    static PluginInfo info() { return named("shader"); }
    void shade(const RenderContext&, const Rect&, ImageRGBA&) const override {}
};

}  // namespace

TEST(SdkHeader, test01_accessors_return_the_planes_of_their_group) {
    const GBuffer g = frame_of({"Z", "A", "N", "Nv", "albedo", "uv", "id"});
    const FrameView f(g, DepthRange{1.0f, 2.0f}, TileGeometry{});
    EXPECT_EQ(f.width(), 4);
    EXPECT_EQ(f.height(), 3);
    EXPECT_EQ(&f.depth(), &g.plane("Z"));
    EXPECT_EQ(&f.coverage(), &g.plane("A"));
    EXPECT_EQ(&f.normal().y, &g.plane("N.Y"));
    EXPECT_EQ(&f.view_normal().z, &g.plane("Nv.Z"));
    EXPECT_EQ(&f.albedo().g, &g.plane("albedo.G"));
    EXPECT_EQ(&f.uv().v, &g.plane("uv.V"));
    EXPECT_EQ(&f.object_id(), &g.plane("id.object"));
    EXPECT_EQ(&f.material_id(), &g.plane("id.material"));
    EXPECT_EQ(&f.plane("N.X"), &g.plane("N.X"));
    EXPECT_EQ(f.depth_range().nearest, 1.0f);
    EXPECT_EQ(f.depth_range().farthest, 2.0f);
}

TEST(SdkHeader, test02_a_group_the_plugin_did_not_read_is_an_error_naming_it) {
    const GBuffer g = frame_of({"Z", "A"});
    const FrameView f(g, std::nullopt, TileGeometry{});
    EXPECT_EQ(error_of([&] { f.albedo(); }),
              "the frame has no 'albedo' channels (albedo.R): list 'albedo' in the plugin's reads()");
    EXPECT_NE(error_of([&] { f.plane("N.X"); }).find("list 'N' in the plugin's reads()"), std::string::npos);
    EXPECT_NE(error_of([&] { f.depth_range(); }).find("no depth range"), std::string::npos);
}

TEST(SdkHeader, test03_an_empty_depth_range_says_so) {
    EXPECT_TRUE(DepthRange{}.empty());
    EXPECT_FALSE((DepthRange{3.0f, 3.0f}.empty()));
}

TEST(SdkHeader, test04_the_base_class_gives_the_kind_and_the_output) {
    EXPECT_EQ(plugin_info<SomeDetector>().kind, PluginKind::Edge);
    EXPECT_EQ(plugin_info<SomeDetector>().output, EdgeOutput::Image);
    EXPECT_EQ(plugin_info<SomeGenerator>().kind, PluginKind::Edge);
    EXPECT_EQ(plugin_info<SomeGenerator>().output, EdgeOutput::Lines);
    EXPECT_EQ(plugin_info<SomeShader>().kind, PluginKind::Shader);
    EXPECT_EQ(plugin_info<SomeShader>().name, "shader");
}

TEST(SdkHeader, test05_the_abi_of_this_build_names_its_toolchain) {
    const PluginAbi abi = plugin_abi_of_this_build();
    EXPECT_EQ(abi.version, kPluginAbiVersion);
    EXPECT_EQ(abi.gxx_abi_version, uint32_t(__GXX_ABI_VERSION));
    EXPECT_EQ(abi.cxx11_abi, uint32_t(_GLIBCXX_USE_CXX11_ABI));
    EXPECT_EQ(abi.sizeof_render_context, sizeof(RenderContext));
    EXPECT_EQ(abi.sizeof_string, sizeof(std::string));
}
