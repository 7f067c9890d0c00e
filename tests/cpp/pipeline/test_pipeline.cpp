// The pipeline: what it computes, what it skips (asserted through counters,
// not times), its errors, and its determinism.
#include "toonkit/error.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"

#include "tests/cpp/support/test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace toonkit;
using toonkit::test_support::error_of;

namespace {

Style style_of(const std::string& json) { return Style::parse(json, "test.json", Registry::global()); }

bool has_skip(const Stats& s, const std::string& what_prefix, const std::string& why_part) {
    return std::any_of(s.skips.begin(), s.skips.end(), [&](const auto& k) {
        return k.first.rfind(what_prefix, 0) == 0 && k.second.find(why_part) != std::string::npos;
    });
}

const Scene& teapot() {
    static Scene s = make_teapot_scene();
    return s;
}

RenderOptions small(int w = 160, int h = 120) {
    RenderOptions o;
    o.width = w;
    o.height = h;
    return o;
}

}  // namespace

TEST(Pipeline, test01_depth_only_style_rasterizes_only_depth_and_coverage) {
    Style s = style_of(R"({"shader": {"plugin": "flat"}, "edges": [{"plugin": "sobel", "source": "Z"}]})");
    Frame f = render(teapot(), s, small(), Registry::global());
    // flat reads albedo; sobel on Z reads Z: no normals, no uv, no ids.
    EXPECT_TRUE(f.aovs.has("Z"));
    EXPECT_TRUE(f.aovs.has("A"));
    EXPECT_FALSE(f.aovs.has("N.X"));
    EXPECT_FALSE(f.aovs.has("Nv.X"));
    EXPECT_FALSE(f.aovs.has("uv.U"));
    EXPECT_FALSE(f.aovs.has("id.object"));
    EXPECT_TRUE(has_skip(f.stats, "raster: N", "no active plugin"));
    EXPECT_TRUE(has_skip(f.stats, "raster: Nv", "no active plugin"));
    // Z (1) + A (1) + albedo (3) channels.
    EXPECT_EQ(f.stats.counter("channels_written"), 5);
    // The teapot has no texture: albedo is the material factor alone.
    EXPECT_TRUE(has_skip(f.stats, "raster: texture sampling", "no material in the scene has a texture"));
}

TEST(Pipeline, test02_empty_tiles_skip_shading_and_filters) {
    // A wide image with the teapot in the middle leaves whole tiles empty.
    Style s = style_of(R"({"shader": {"plugin": "flat"}, "edges": [{"plugin": "sobel", "source": "Z"}]})");
    Frame f = render(teapot(), s, small(640, 160), Registry::global());
    const int64_t total = f.stats.counter("tiles_total");
    const int64_t empty = f.stats.counter("tiles_empty");
    EXPECT_EQ(total, 20 * 5);
    EXPECT_GT(empty, 0);
    EXPECT_EQ(f.stats.counter("shader_tiles_skipped"), empty);
    EXPECT_EQ(f.stats.counter("shader_tiles_run"), total - empty);
    // A filter also runs on empty tiles next to geometry (its radius reaches in).
    EXPECT_LE(f.stats.counter("edge[0]:sobel.tiles_skipped"), empty);
    EXPECT_EQ(f.stats.counter("edge[0]:sobel.tiles_run") + f.stats.counter("edge[0]:sobel.tiles_skipped"), total);
}

TEST(Pipeline, test03_the_default_style_draws_lines_over_a_cel_fill) {
    Frame f = render(teapot(), Style::default_style(Registry::global()), small(320, 240), Registry::global());
    ASSERT_EQ(f.image.width(), 320);
    size_t dark = 0, covered = 0;
    for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x) {
            const float* p = f.image.pixel(x, y);
            for (int c = 0; c < 4; ++c) ASSERT_TRUE(std::isfinite(p[c]));
            if (std::max({p[0], p[1], p[2]}) < 0.05f) ++dark;
            if (f.aovs.plane("A").at(x, y) > 0.0f) ++covered;
        }
    EXPECT_GT(covered, size_t(320 * 240 / 10));
    EXPECT_GT(dark, size_t(200));           // outlines were drawn
    EXPECT_LT(dark, covered / 2);           // but the fill is not all line
    EXPECT_TRUE(f.aovs.has("edges.0_sobel"));
    EXPECT_TRUE(f.aovs.has("edges.1_contour"));
}

TEST(Pipeline, test04_same_bytes_for_any_thread_count) {
    Style s = Style::default_style(Registry::global());
    RenderOptions one = small(), two = small();
    one.threads = 1;
    two.threads = 2;
    Frame a = render(teapot(), s, one, Registry::global());
    Frame b = render(teapot(), s, two, Registry::global());
    Frame c = render(teapot(), s, small(), Registry::global());
    const size_t bytes = size_t(a.image.width()) * a.image.height() * 4 * sizeof(float);
    EXPECT_EQ(std::memcmp(a.image.data(), b.image.data(), bytes), 0);
    EXPECT_EQ(std::memcmp(a.image.data(), c.image.data(), bytes), 0);
}

TEST(Pipeline, test05_bad_options_are_clear_errors_before_allocating) {
    Style s = Style::default_style(Registry::global());
    RenderOptions o = small();
    o.width = 0;
    EXPECT_EQ(error_of([&] { render(teapot(), s, o, Registry::global()); }),
              "render options: image size 0x120 must be positive");
    o = small();
    o.ssaa = 9;
    EXPECT_EQ(error_of([&] { render(teapot(), s, o, Registry::global()); }), "render options: ssaa 9 must be in [1, 8]");
    o = small(30000, 30000);
    EXPECT_EQ(error_of([&] { render(teapot(), s, o, Registry::global()); }).rfind(
                  "render options: image 30000x30000 at ssaa 1 needs 900000000 working pixels", 0),
              0u);
    o = small();
    o.camera = "nope";
    EXPECT_EQ(error_of([&] { render(teapot(), s, o, Registry::global()); }).rfind(
                  "<teapot>: no camera named 'nope' (cameras: ", 0),
              0u);
}

TEST(Pipeline, test06_an_empty_scene_is_refused_naming_it) {
    Scene empty;
    empty.source = "empty.gltf";
    const std::string msg = error_of([&] { render(empty, Style::default_style(Registry::global()), small(), Registry::global()); });
    EXPECT_EQ(msg.rfind("empty.gltf", 0), 0u) << msg;
}

TEST(Pipeline, test07_supersampling_resolves_to_the_output_size) {
    RenderOptions o = small(80, 60);
    o.ssaa = 3;
    o.extra_groups = {"N", "id"};
    Frame f = render(teapot(), Style::default_style(Registry::global()), o, Registry::global());
    EXPECT_EQ(f.image.width(), 80);
    EXPECT_EQ(f.image.height(), 60);
    EXPECT_EQ(f.aovs.plane("Z").width(), 80);
    EXPECT_EQ(f.aovs.plane("edges.0_sobel").height(), 60);
    // Fractional coverage appears on the silhouette.
    const Plane& a = f.aovs.plane("A");
    bool fractional = false;
    for (size_t i = 0; i < a.size(); ++i) fractional = fractional || (a.data()[i] > 0.0f && a.data()[i] < 1.0f);
    EXPECT_TRUE(fractional);
}

TEST(Pipeline, test08_aovs_not_asked_for_are_not_resolved_and_the_image_is_the_same) {
    RenderOptions o = small(80, 60);
    o.ssaa = 2;
    const Style style = Style::default_style(Registry::global());
    const Frame with = render(teapot(), style, o, Registry::global());
    o.aovs = false;
    const Frame without = render(teapot(), style, o, Registry::global());
    EXPECT_TRUE(without.aovs.planes().empty());
    EXPECT_FALSE(with.aovs.planes().empty());
    const auto& skips = without.stats.skips;
    EXPECT_TRUE(std::any_of(skips.begin(), skips.end(), [](const auto& s) { return s.first == "resolve"; }));
    ASSERT_EQ(with.image.width(), without.image.width());
    EXPECT_EQ(0, std::memcmp(with.image.data(), without.image.data(), size_t(80) * 60 * 4 * sizeof(float)));
}

TEST(Pipeline, test09_buffers_reused_from_an_earlier_frame_give_the_bytes_of_new_ones) {
    // A frame's buffers (fill, edge masks, G-buffer planes) come back to the
    // pixel pool when the frame is dropped, and the next frame of the size
    // reuses them with their old contents (pixel_pool.h). Poison them: every
    // pixel the next frame does not write must still come out as on fresh
    // memory, and no NaN may reach a plugin's output check.
    const Style s = Style::default_style(Registry::global());
    const RenderOptions o = small(200, 96);  // the teapot leaves empty tiles at the sides
    uintptr_t old_image = 0, old_mask = 0;
    {
        Frame poisoned = render(teapot(), s, o, Registry::global());
        old_image = reinterpret_cast<uintptr_t>(poisoned.image.data());
        old_mask = reinterpret_cast<uintptr_t>(poisoned.aovs.plane("edges.0_sobel").data());
        const size_t n = size_t(poisoned.image.width()) * poisoned.image.height() * 4;
        std::fill_n(poisoned.image.data(), n, std::nanf(""));
        for (auto& [name, plane] : poisoned.aovs.planes()) std::fill_n(plane.data(), plane.size(), std::nanf(""));
    }
    Frame reused = render(teapot(), s, o, Registry::global());
    // The pool handed the poisoned storage back (the fill becomes the image at ssaa 1).
    EXPECT_EQ(reinterpret_cast<uintptr_t>(reused.image.data()), old_image);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(reused.aovs.plane("edges.0_sobel").data()), old_mask);
    // Rendered while `reused` holds its buffers: these are other ones.
    Frame other = render(teapot(), s, o, Registry::global());
    ASSERT_NE(other.image.data(), reused.image.data());
    const size_t bytes = size_t(o.width) * o.height * 4 * sizeof(float);
    EXPECT_EQ(std::memcmp(reused.image.data(), other.image.data(), bytes), 0);
    ASSERT_EQ(reused.aovs.planes().size(), other.aovs.planes().size());
    for (const auto& [name, plane] : other.aovs.planes()) {
        SCOPED_TRACE(name);
        ASSERT_TRUE(reused.aovs.has(name));
        EXPECT_EQ(std::memcmp(reused.aovs.plane(name).data(), plane.data(), plane.size() * sizeof(float)), 0);
    }
}

TEST(Pipeline, test10_aov_channels_are_the_groups_in_order_then_the_edge_masks) {
    Style s = style_of(R"({"shader": {"plugin": "flat"},
                           "edges": [{"plugin": "sobel", "source": "Z"}, {"plugin": "id_boundary"}]})");
    RenderOptions o = small();
    o.extra_groups = {"N", "uv"};
    const Frame f = render(teapot(), s, o, Registry::global());
    std::vector<std::string> names;
    for (const auto& [name, plane] : aov_channels(f)) {
        EXPECT_EQ(plane, &f.aovs.plane(name)) << name;
        names.push_back(name);
    }
    EXPECT_EQ(names, (std::vector<std::string>{"Z", "N.X", "N.Y", "N.Z", "albedo.R", "albedo.G", "albedo.B", "uv.U",
                                               "uv.V", "id.object", "id.material", "A", "edges.0_sobel",
                                               "edges.1_id_boundary"}));
}

TEST(Pipeline, test11_every_detector_has_a_mask_numbered_as_the_style_numbers_it) {
    // Issue 28: masks were numbered by the image-space ones that ran, so
    // edges[2] of the style was edges.1_contour in the file, and the
    // object-space and skipped detectors had none.
    Style s = style_of(R"({"shader": {"plugin": "flat"},
                           "edges": [{"plugin": "silhouette"}, {"plugin": "sobel", "source": "albedo"},
                                     {"plugin": "contour", "source": "Z"}],
                           "lines": {"width": 2}})");
    RenderOptions o = small();
    o.ssaa = 2;
    const Frame f = render(teapot(), s, o, Registry::global());
    ASSERT_TRUE(has_skip(f.stats, "edge[1]:sobel", "albedo cannot vary"));
    for (const char* name : {"edges.0_silhouette", "edges.1_sobel", "edges.2_contour"}) {
        ASSERT_TRUE(f.aovs.has(name)) << name;
        EXPECT_EQ(f.aovs.plane(name).width(), 160) << name;
    }
    EXPECT_FALSE(f.aovs.has("edges.0_contour"));
    // The skipped detector found nothing.
    const Plane& skipped = f.aovs.plane("edges.1_sobel");
    EXPECT_TRUE(std::all_of(skipped.data(), skipped.data() + skipped.size(), [](float v) { return v == 0.0f; }));
    // The object-space one's mask is its lines' coverage: nonzero at every
    // polyline vertex (output pixels), in [0, 1], and zero far from them.
    const Plane& silhouette = f.aovs.plane("edges.0_silhouette");
    ASSERT_FALSE(f.lines.empty());
    size_t vertices = 0;
    for (const Polyline& line : f.lines)
        for (const Vec2& p : line.points) {
            const int x = std::clamp(int(p.x), 0, 159), y = std::clamp(int(p.y), 0, 119);
            EXPECT_GT(silhouette.at(x, y), 0.0f) << p.x << ", " << p.y;
            ++vertices;
        }
    EXPECT_GT(vertices, 10u);
    size_t on = 0;
    for (size_t i = 0; i < silhouette.size(); ++i) {
        EXPECT_LE(silhouette.data()[i], 1.0f);
        on += silhouette.data()[i] > 0.5f;
    }
    EXPECT_GT(on, vertices / 4);
    EXPECT_LT(on, silhouette.size() / 4);  // lines, not the teapot's area
    EXPECT_EQ(silhouette.at(0, 0), 0.0f);
}

TEST(Pipeline, test12_a_value_a_plugin_refuses_in_create_is_named_by_its_json_path) {
    // Issue 28: a missing ramp_texture was "test.json: shader: plugin 'toon':
    // create failed: ...", without the parameter.
    const std::string texture = error_of(
        [] { render(teapot(), style_of(R"({"shader": {"plugin": "toon", "ramp_texture": "/no/such/ramp.png"}})"),
                    small(), Registry::global()); });
    EXPECT_EQ(texture.rfind("test.json: shader.ramp_texture: /no/such/ramp.png: ", 0), 0u) << texture;
    const std::string luma = error_of(
        [] { render(teapot(), style_of(R"({"edges": [{"plugin": "sobel", "source": "Z", "luma": true}]})"), small(),
                    Registry::global()); });
    EXPECT_EQ(luma, "test.json: edges[0].luma: needs a three-channel source (Nv, N, albedo, normal_map), not 'Z'");
}

TEST(Pipeline, test13_the_default_style_and_a_bare_toon_shader_shade_alike) {
    // Issue 28: Style() had the highlight on and {"plugin": "toon"} off.
    const Style default_style = Style::default_style(Registry::global());
    const Style bare = style_of(R"({"shader": {"plugin": "toon"}})");
    EXPECT_EQ(default_style.shader.params.get_bool("specular"), bare.shader.params.get_bool("specular"));
    EXPECT_FALSE(bare.shader.params.get_bool("specular"));
    Style fill_only = default_style;
    fill_only.edges.clear();
    const Frame a = render(teapot(), fill_only, small(), Registry::global());
    const Frame b = render(teapot(), bare, small(), Registry::global());
    ASSERT_EQ(a.image.width(), b.image.width());
    const size_t bytes = size_t(a.image.width()) * size_t(a.image.height()) * 4 * sizeof(float);
    EXPECT_EQ(std::memcmp(a.image.data(), b.image.data(), bytes), 0);
    EXPECT_EQ(a.stats.counter("toon.highlight_pixels"), 0);
}
