// The plugin boundary under misbehaving plugins: a shader that writes NaN,
// an edge detector that writes +inf, one that throws. Each render fails with
// an error naming the plugin (and, for bad values, the pixel), and the host
// renders the next frame with good plugins as if nothing happened.
#include "stress_util.h"

using namespace stress;

namespace {

const char* kLibraries[] = {TOONKIT_STRESS_PLUGIN_DIR "/nan_shader/toonkit_test_nan_shader.so",
                            TOONKIT_STRESS_PLUGIN_DIR "/inf_edge/toonkit_test_inf_edge.so",
                            TOONKIT_STRESS_PLUGIN_DIR "/throw_edge/toonkit_test_throw_edge.so"};

}  // namespace

TEST(StressPluginBoundary, test01_bad_outputs_are_named_and_the_next_frame_renders) {
    Registry& registry = Registry::global();
    for (const char* path : kLibraries) registry.load_path(path);
    const Scene teapot = make_teapot_scene();
    const Style nan_shader = Style::parse(R"({"shader": {"plugin": "test_nan_shader"}})", "nan.json", registry);
    const Style inf_edge =
        Style::parse(R"({"shader": {"plugin": "flat"}, "edges": [{"plugin": "test_inf_edge"}]})", "inf.json", registry);
    const Style throw_edge =
        Style::parse(R"({"shader": {"plugin": "flat"}, "edges": [{"plugin": "test_throw_edge"}]})", "throw.json", registry);
    const RenderOptions o = size_of(64, 48);
    const Frame before = render_checked(teapot, Style::default_style(registry), o, "before");
    EXPECT_EQ(error_of([&] { render(teapot, nan_shader, o, registry); }),
              "plugin 'test_nan_shader': shade wrote nan at pixel (0, 0)");
    EXPECT_EQ(error_of([&] { render(teapot, inf_edge, o, registry); }),
              "plugin 'test_inf_edge': detect wrote inf at pixel (3, 2)");
    EXPECT_EQ(error_of([&] { render(teapot, throw_edge, o, registry); }),
              "plugin 'test_throw_edge': detect failed: deliberate failure");
    // Beside good detectors (run rect by rect with it when their radius
    // reaches as many tiles), before or after it, the bad one is still named.
    for (const char* edges : {R"([{"plugin": "sobel"}, {"plugin": "test_inf_edge"}, {"plugin": "contour"}])",
                              R"([{"plugin": "test_inf_edge"}, {"plugin": "sobel"}])"}) {
        const Style mixed = Style::parse(std::string(R"({"shader": {"plugin": "flat"}, "edges": )") + edges + "}",
                                         "mixed.json", registry);
        EXPECT_EQ(error_of([&] { render(teapot, mixed, o, registry); }),
                  "plugin 'test_inf_edge': detect wrote inf at pixel (3, 2)")
            << edges;
    }
    // The next frame: the same bytes as before the failures.
    const Frame after = render_checked(teapot, Style::default_style(registry), o, "after");
    EXPECT_EQ(to_8bit(before.image), to_8bit(after.image));
}
