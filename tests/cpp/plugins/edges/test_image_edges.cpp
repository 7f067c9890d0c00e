// The image-space edge plugins (sobel, contour, id_boundary), built in
// directly (TOONKIT_PLUGIN_STATIC) and run on G-buffers made by hand.
#define TOONKIT_PLUGIN_STATIC
#include "plugins/edges/contour.cpp"
#include "plugins/edges/id_boundary.cpp"
#include "plugins/edges/sobel.cpp"

#include "plugin/param_validation.h"
#include "toonkit/error.h"
#include "toonkit/plugin_host.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <functional>

using namespace toonkit;

namespace {

constexpr int W = 8, H = 6;

// Fills every channel of `groups` with f(channel, x, y).
GBuffer make_gbuffer(const std::vector<std::string>& groups,
                     const std::function<float(const std::string&, int, int)>& f) {
    GBuffer g(W, H);
    for (const std::string& group : groups) g.add_group(group);
    for (auto& [name, plane] : g.planes())
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) plane.at(x, y) = f(name, x, y);
    return g;
}

struct Frame {
    Scene scene;
    Camera camera;
    RasterStats raster;
    PassReport report;
};

template <typename Plugin>
Plane run(const Plugin& plugin, const GBuffer& g, Frame& frame) {
    RenderContext ctx{frame.scene, frame.camera, make_frame_view(g, frame.raster), g.width(), g.height(), 1,
                      &frame.report};
    Plane out(g.width(), g.height(), -1.0f);
    // Two tiles, so the tile seams are crossed too.
    plugin.detect(ctx, Rect{0, 0, W / 2, H}, out);
    plugin.detect(ctx, Rect{W / 2, 0, W, H}, out);
    return out;
}

// The detector as the paper draws it ("thin": false: detect() writes the
// mask), unless the test asks for its centre lines.
template <typename Plugin>
std::unique_ptr<Plugin> make(nlohmann::json params) {
    std::vector<std::string> problems;
    if (!params.contains("thin")) params["thin"] = false;
    const Params p = validate_params(Plugin::info().params, params, "edges[0]", problems);
    EXPECT_TRUE(problems.empty()) << problems.front();
    return Plugin::create(p);
}

// Depth: near surface (z) in columns 0-3, far one (ratio * z) in 4-7.
GBuffer depth_step(float z, float ratio) {
    return make_gbuffer({"Z"}, [&](const std::string&, int x, int) { return x < 4 ? z : z * ratio; });
}

void expect_columns(const Plane& out, const std::vector<float>& expected, float tolerance = 0.0f) {
    for (int y = 0; y < out.height(); ++y)
        for (int x = 0; x < out.width(); ++x)
            EXPECT_NEAR(out.at(x, y), expected[x], tolerance) << "x=" << x << " y=" << y;
}

}  // namespace

TEST(Sobel, test01_create_with_defaults) {
    std::vector<std::string> problems;
    const Params p = validate_params(SobelEdges::info().params, nlohmann::json::object(), "edges[0]", problems);
    EXPECT_TRUE(problems.empty());
    EXPECT_EQ(p.get_int("size"), 3);
    EXPECT_EQ(p.get_string("source"), "Nv");
    EXPECT_NE(SobelEdges::create(p), nullptr);
    EXPECT_EQ(SobelEdges::reads(p), (ChannelSet{"Z", "Nv"}));
}

TEST(Sobel, test02_parameters_out_of_range) {
    std::vector<std::string> problems;
    validate_params(SobelEdges::info().params,
                    {{"size", 7}, {"threshold", 0}, {"source", "depth"}, {"magnitude", "max"}}, "edges[0]", problems);
    ASSERT_EQ(problems.size(), 4u);
    std::string all;
    for (const auto& p : problems) all += p + "\n";
    for (const char* key : {"edges[0].size", "edges[0].threshold", "edges[0].source", "edges[0].magnitude"})
        EXPECT_NE(all.find(key), std::string::npos) << all;
    // size 4 is no kernel: the table allows 3 and 5, and the message lists them.
    std::vector<std::string> four;
    validate_params(SobelEdges::info().params, {{"size", 4}}, "edges[0]", four);
    EXPECT_EQ(four, std::vector<std::string>{"edges[0].size: 4 is not one of 3, 5"});
    std::vector<std::string> none;
    // luma on a one-channel source names the parameter.
    const Params luma_z = validate_params(SobelEdges::info().params, {{"source", "Z"}, {"luma", true}}, "e", none);
    try {
        SobelEdges::create(luma_z);
        ADD_FAILURE() << "luma on Z accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("luma"), std::string::npos) << e.what();
    }
}

TEST(Sobel, test03_depth_step_is_relative_and_scale_free) {
    // ln(1.5 z) - ln z = 0.405 at any z: the two columns beside the step see
    // strength 0.405 (G = 4 * 0.405, / 4), above the 0.25 threshold.
    const std::vector<float> expected{0, 0, 0, 1, 1, 0, 0, 0};
    for (int size : {3, 5})
        for (float z : {1e-4f, 1e-3f, 1.0f, 1e4f, 1e6f}) {
            Frame frame;
            auto sobel = make<SobelEdges>({{"source", "Z"}, {"size", size}});
            expect_columns(run(*sobel, depth_step(z, 1.5f), frame), expected);
        }
    // A 20% step (ln 1.2 = 0.182) stays under 0.25, at every scale.
    for (float z : {1e-4f, 1.0f, 1e6f}) {
        Frame frame;
        auto sobel = make<SobelEdges>({{"source", "Z"}});
        expect_columns(run(*sobel, depth_step(z, 1.2f), frame), std::vector<float>(8, 0.0f));
    }
}

TEST(Sobel, test04_background_silhouette_found_once_no_nan) {
    // Surface at depth 3 in columns 0-3, background (+inf) in 4-7: only
    // column 3 (the object's side) is an edge; no NaN anywhere.
    for (int size : {3, 5}) {
        Frame frame;
        auto sobel = make<SobelEdges>({{"source", "Z"}, {"size", size}});
        const GBuffer g = make_gbuffer({"Z"}, [](const std::string&, int x, int) {
            return x < 4 ? 3.0f : GBuffer::background_value("Z");
        });
        const Plane out = run(*sobel, g, frame);
        const std::vector<float> expected = size == 3 ? std::vector<float>{0, 0, 0, 1, 0, 0, 0, 0}
                                                      : std::vector<float>{0, 0, 1, 1, 0, 0, 0, 0};
        expect_columns(out, expected);
    }
    // All background: nothing, no NaN.
    Frame frame;
    auto sobel = make<SobelEdges>({{"source", "Z"}});
    const GBuffer empty = make_gbuffer({"Z"}, [](const std::string&, int, int) { return INFINITY; });
    expect_columns(run(*sobel, empty, frame), std::vector<float>(8, 0.0f));
}

TEST(Sobel, test05_constant_source_gives_no_edges_even_at_the_frame) {
    for (const char* source : {"Z", "Nv", "N", "albedo", "uv", "normal_map"}) {
        Frame frame;
        auto sobel = make<SobelEdges>({{"source", source}, {"threshold", 1e-6}});
        const GBuffer g = make_gbuffer({"Z", "Nv", "N", "albedo", "uv"},
                                       [](const std::string& c, int, int) { return c == "Z" ? 5.0f : 0.3f; });
        expect_columns(run(*sobel, g, frame), std::vector<float>(8, 0.0f));
    }
}

TEST(Sobel, test06_channels_combine_by_max_and_luma) {
    // Nv.x steps by 0.3 (strength 0.3), Nv.y by 0.1: the max is 0.3.
    const GBuffer g = make_gbuffer({"Z", "Nv", "albedo"}, [](const std::string& c, int x, int) {
        if (c == "Z") return 2.0f;
        if (c == "Nv.X") return x < 4 ? 0.0f : 0.3f;
        if (c == "Nv.Y") return x < 4 ? 0.0f : 0.1f;
        if (c == "albedo.R") return x < 4 ? 1.0f : 0.0f;  // red | blue: luma 0.3 | 0.11
        if (c == "albedo.B") return x < 4 ? 0.0f : 1.0f;
        return 0.0f;
    });
    Frame frame;
    expect_columns(run(*make<SobelEdges>({{"threshold", 0.29}}), g, frame), {0, 0, 0, 1, 1, 0, 0, 0});
    expect_columns(run(*make<SobelEdges>({{"threshold", 0.31}}), g, frame), std::vector<float>(8, 0.0f));
    // Luma step 0.3 - 0.11 = 0.19; without luma the channel max is 1.
    auto luma = [](double t) { return make<SobelEdges>({{"source", "albedo"}, {"luma", true}, {"threshold", t}}); };
    expect_columns(run(*luma(0.18), g, frame), {0, 0, 0, 1, 1, 0, 0, 0});
    expect_columns(run(*luma(0.20), g, frame), std::vector<float>(8, 0.0f));
    expect_columns(run(*make<SobelEdges>({{"source", "albedo"}, {"threshold", 0.99}}), g, frame),
                   {0, 0, 0, 1, 1, 0, 0, 0});
}

TEST(Sobel, test07_albedo_has_no_silhouette_normals_do) {
    // A surface of one colour and normal (0, 0, 1) in columns 0-3, background
    // after: albedo edges are texture edges (none here); normal edges see
    // the black background and mark the object side once.
    const GBuffer g = make_gbuffer({"Z", "Nv", "albedo"}, [](const std::string& c, int x, int) {
        if (x >= 4) return GBuffer::background_value(c);
        return c == "Z" ? 2.0f : (c == "Nv.Z" ? 1.0f : 0.6f);
    });
    Frame frame;
    expect_columns(run(*make<SobelEdges>({{"source", "albedo"}, {"threshold", 0.01}}), g, frame),
                   std::vector<float>(8, 0.0f));
    expect_columns(run(*make<SobelEdges>({{"source", "Nv"}}), g, frame), {0, 0, 0, 1, 0, 0, 0, 0});
}

TEST(Sobel, test08_normal_map_source_uses_the_light_set) {
    // N.X flips from -0.6 to 0.6: two_pass (= N) sees a step of 1.2, one_pass
    // (= |N|) none.
    const GBuffer g = make_gbuffer({"Z", "N"}, [](const std::string& c, int x, int) {
        if (c == "Z") return 2.0f;
        if (c == "N.X") return x < 4 ? -0.6f : 0.6f;
        return c == "N.Z" ? 0.8f : 0.0f;
    });
    Frame frame;
    expect_columns(run(*make<SobelEdges>({{"source", "normal_map"}}), g, frame), {0, 0, 0, 1, 1, 0, 0, 0});
    expect_columns(run(*make<SobelEdges>({{"source", "normal_map"}, {"normal_map_mode", "one_pass"}}), g, frame),
                   std::vector<float>(8, 0.0f));
}

TEST(Sobel, test09_skip_when_the_source_cannot_vary) {
    Frame frame;
    Mesh mesh;
    mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    mesh.indices = {0, 1, 2};
    frame.scene.meshes.push_back(mesh);
    frame.scene.materials.push_back(Material{});
    frame.scene.instances.push_back(Instance{});
    const GBuffer g = depth_step(1.0f, 2.0f);
    RenderContext ctx{frame.scene, frame.camera, make_frame_view(g, frame.raster), W, H, 1, &frame.report};
    EXPECT_TRUE(make<SobelEdges>({{"source", "albedo"}, {"luma", true}})->skip_reason(ctx).has_value());
    EXPECT_TRUE(make<SobelEdges>({{"source", "uv"}})->skip_reason(ctx).has_value());
    EXPECT_FALSE(make<SobelEdges>({{"source", "Z"}})->skip_reason(ctx).has_value());
    EXPECT_TRUE(make<ContourEdges>({{"source", "albedo"}})->skip_reason(ctx).has_value());
    // A second instance with another colour: albedo can vary.
    Material red;
    red.base_color = Vec4(1, 0, 0, 1);
    frame.scene.materials.push_back(red);
    Instance second;
    second.material = 1;
    second.object_id = 2;
    frame.scene.instances.push_back(second);
    EXPECT_FALSE(make<SobelEdges>({{"source", "albedo"}})->skip_reason(ctx).has_value());
}

TEST(Contour, test01_kp_zero_is_rejected_naming_it) {
    std::vector<std::string> problems;
    validate_params(ContourEdges::info().params, {{"kp", 0}}, "edges[1]", problems);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("edges[1].kp"), std::string::npos) << problems[0];
    problems.clear();
    validate_params(ContourEdges::info().params, {{"kp", 1}}, "edges[1]", problems);
    EXPECT_TRUE(problems.empty());
    const Params defaults = default_params(ContourEdges::info().params);
    EXPECT_DOUBLE_EQ(defaults.get_float("kp"), 0.2);
}

TEST(Contour, test02_depth_step_hand_computed_kp_1) {
    // d = ln 1.5 between columns 3 and 4: g = 0.125 (1 + 2 + 1) d = d / 2 on
    // columns 3 and 4; p = (d / 2)^2 with kp = 1 on columns 2..5.
    const float d = std::log(1.5f), p = 0.25f * d * d;
    for (float z : {1e-4f, 1.0f, 1e6f}) {
        Frame frame;
        expect_columns(run(*make<ContourEdges>({{"source", "Z"}, {"kp", 1}}), depth_step(z, 1.5f), frame),
                       {0, 0, p, p, p, p, 0, 0}, 2e-6f);
    }
    // The paper's kp = 0.2: (0.2027 / 0.2)^2 = 1.027 -> clamped to 1.
    Frame frame;
    expect_columns(run(*make<ContourEdges>({{"source", "Z"}}), depth_step(1.0f, 1.5f), frame),
                   {0, 0, 1, 1, 1, 1, 0, 0});
}

TEST(Contour, test03_normal_source_is_filtered_as_its_greyscale) {
    // Nv.Y steps by 1: greyscale step 0.59; g = 0.295, kp = 1: p = 0.087025.
    const GBuffer g = make_gbuffer({"Z", "Nv"}, [](const std::string& c, int x, int) {
        if (c == "Z") return 2.0f;
        return c == "Nv.Y" ? (x < 4 ? 0.0f : 1.0f) : 0.0f;
    });
    Frame frame;
    const float p = 0.295f * 0.295f;
    expect_columns(run(*make<ContourEdges>({{"source", "Nv"}, {"kp", 1}}), g, frame), {0, 0, p, p, p, p, 0, 0}, 1e-6f);
}

// Centre lines (the default): detect() writes the unthresholded strength and
// response() says how the host finishes it. A 1.5x depth step: sobel's
// strength ln 1.5 on the columns beside it (G / 4, as above), contour's
// gmax - gmin = ln(1.5) / 2 over columns 2-5 (g = d / 2 on columns 3 and 4).
TEST(CentreLineResponse, test01_thin_detectors_write_their_strength_and_say_how_to_finish_it) {
    const float d = std::log(1.5f);
    Frame frame;
    auto sobel = make<SobelEdges>({{"source", "Z"}, {"thin", true}, {"threshold", 0.3}, {"low", 0.4}});
    expect_columns(run(*sobel, depth_step(1.0f, 1.5f), frame), {0, 0, 0, d, d, 0, 0, 0}, 2e-6f);
    const EdgeResponse r = sobel->response();
    EXPECT_TRUE(r.strength);
    EXPECT_TRUE(r.thin);
    EXPECT_FLOAT_EQ(r.threshold, 0.3f);
    EXPECT_FLOAT_EQ(r.low, 0.4f);
    EXPECT_EQ(r.raw, RawMask::Step);
    EXPECT_EQ(r.source, "sobel:Z");

    auto contour = make<ContourEdges>({{"source", "Z"}, {"thin", true}});
    expect_columns(run(*contour, depth_step(1.0f, 1.5f), frame), {0, 0, d / 2, d / 2, d / 2, d / 2, 0, 0}, 2e-6f);
    EXPECT_EQ(contour->response().raw, RawMask::Square);
    EXPECT_FLOAT_EQ(contour->response().threshold, 0.2f);
    EXPECT_EQ(contour->response().source, "contour:Z");

    // The paper's look at a set threshold: the plugin writes the mask itself.
    EXPECT_FALSE(make<SobelEdges>({{"source", "Z"}})->response().strength);
    EXPECT_FALSE(make<ContourEdges>({{"source", "Z"}})->response().strength);
}

// "auto": threshold 0 (the host sets it from the frame), with or without thin;
// any other word is refused naming the parameter.
TEST(CentreLineResponse, test02_auto_thresholds_are_left_to_the_host) {
    auto sobel = make<SobelEdges>({{"threshold", "auto"}});
    EXPECT_TRUE(sobel->response().strength);
    EXPECT_FALSE(sobel->response().thin);
    EXPECT_EQ(sobel->response().threshold, 0.0f);
    auto contour = make<ContourEdges>({{"kp", "auto"}, {"thin", true}});
    EXPECT_TRUE(contour->response().thin);
    EXPECT_EQ(contour->response().threshold, 0.0f);
    std::vector<std::string> problems;
    validate_params(SobelEdges::info().params, {{"threshold", "high"}}, "edges[0]", problems);
    ASSERT_EQ(problems.size(), 1u);
    EXPECT_NE(problems[0].find("edges[0].threshold: expected a number or \"auto\""), std::string::npos)
        << problems[0];
    problems.clear();
    validate_params(SobelEdges::info().params, {{"low", 0}}, "edges[0]", problems);
    EXPECT_EQ(problems.size(), 1u);
}

TEST(IdBoundary, test01_marks_the_nearer_side_once) {
    // Object 1 (near, z = 1) in columns 0-2, object 2 (z = 4) in 3-5,
    // background in 6-7. The 1|2 boundary is drawn on object 1's side, the
    // 2|background one on object 2's side.
    const GBuffer g = make_gbuffer({"Z", "id"}, [](const std::string& c, int x, int) {
        const int object = x < 3 ? 1 : (x < 6 ? 2 : 0);
        if (c == "Z") return object == 0 ? INFINITY : (object == 1 ? 1.0f : 4.0f);
        return float(object);
    });
    Frame frame;
    expect_columns(run(*make<IdBoundaryEdges>(nlohmann::json::object()), g, frame), {0, 0, 1, 0, 0, 1, 0, 0});
    expect_columns(run(*make<IdBoundaryEdges>({{"background", false}}), g, frame), {0, 0, 1, 0, 0, 0, 0, 0});
}

TEST(IdBoundary, test02_material_ids_and_skip) {
    // One object, material 1 | material 2 at equal depth: the larger id draws.
    const GBuffer g = make_gbuffer({"Z", "id"}, [](const std::string& c, int x, int) {
        if (c == "Z") return 2.0f;
        if (c == "id.object") return 1.0f;
        return x < 4 ? 1.0f : 2.0f;
    });
    Frame frame;
    expect_columns(run(*make<IdBoundaryEdges>({{"ids", "material"}}), g, frame), {0, 0, 0, 0, 1, 0, 0, 0});
    expect_columns(run(*make<IdBoundaryEdges>({{"ids", "object"}}), g, frame), std::vector<float>(8, 0.0f));
    frame.scene.instances.push_back(Instance{});
    RenderContext ctx{frame.scene, frame.camera, make_frame_view(g, frame.raster), W, H, 1, &frame.report};
    EXPECT_TRUE(make<IdBoundaryEdges>({{"ids", "object"}, {"background", false}})->skip_reason(ctx).has_value());
    EXPECT_FALSE(make<IdBoundaryEdges>({{"ids", "object"}})->skip_reason(ctx).has_value());
}

TEST(EdgeSource, test01_log_depth_is_ln_z_to_a_few_ulp) {
    // The depth source is ln(clamp(Z, FLT_MIN, FLT_MAX)) by a vectorized
    // logarithm: against std::log over every binade (each value's binade
    // walked in 4099 steps), the clamps at both ends, the background (+inf)
    // and a NaN.
    std::vector<float> z;
    for (int e = -126; e <= 127; ++e)
        for (int k = 0; k < 4099; ++k) z.push_back(std::ldexp(1.0f + float(k) / 4099.0f, e));
    for (float v : {0.0f, -0.0f, -1.0f, 1e-45f, FLT_MIN, FLT_MAX, INFINITY, -INFINITY, 1.0f, 1.41421356f, 1.4142137f})
        z.push_back(v);
    GBuffer g(int(z.size()), 1);
    g.add_group("Z");
    std::copy(z.begin(), z.end(), g.plane("Z").data());
    EdgeSourceOptions options;
    options.source = EdgeSource::Depth;
    const Rect all{0, 0, int(z.size()), 1};
    const EdgeWindow window = make_edge_window(g, options, all, 0);
    const Plane& ln = *window.sources[0];
    double worst = 0;
    for (size_t i = 0; i < z.size(); ++i) {
        const float ref = std::log(std::clamp(z[i], FLT_MIN, FLT_MAX));
        const float got = ln.data()[i];
        // In units of the reference's last place (ulp of 1 near ln = 0).
        const double ulp = std::max(double(std::nextafter(std::fabs(ref), INFINITY) - std::fabs(ref)), 1.2e-7);
        const double err = std::abs(double(got) - double(ref)) / ulp;
        worst = std::max(worst, err);
        ASSERT_LE(err, 2.0) << "z " << z[i] << ": " << got << " against " << ref;
    }
    RecordProperty("worst_ulp", std::to_string(worst));
    std::printf("log depth: worst %.2f ulp over %zu values\n", worst, z.size());
    g.plane("Z").data()[0] = NAN;
    EXPECT_TRUE(std::isnan(make_edge_window(g, options, all, 0).sources[0]->data()[0]));
}

TEST(EdgeSource, test02_background_fill_does_not_depend_on_the_window) {
    // albedo: a covered column at x = 5 (red 0.7), background elsewhere. A
    // window for the tile [6, 8) with margin 2 spans [4, 8); one for the run
    // [2, 8) spans [0, 8). The background pixel x = 6 is one ring from the
    // covered x = 5 in both; x = 4's covered neighbour x = 5 is inside both
    // windows. Before, a window starting at x = 6 (tile [6, 8), margin 0,
    // reach 1) could not see x = 5 and left x = 6 at 0.
    GBuffer g = make_gbuffer({"Z", "albedo", "A"}, [](const std::string& c, int x, int) {
        if (c == "Z") return x == 5 ? 2.0f : INFINITY;
        if (c == "albedo.R") return x == 5 ? 0.7f : 0.0f;
        return x == 5 ? 1.0f : 0.0f;
    });
    EdgeSourceOptions options;
    options.source = EdgeSource::Albedo;
    auto value_at = [&](const Rect& tile, int margin, int x, int y) {
        const EdgeWindow w = make_edge_window(g, options, tile, margin);
        return w.sources[0]->at(x - w.area.x0, y - w.area.y0);
    };
    for (int y = 0; y < H; ++y) {
        EXPECT_EQ(value_at(Rect{6, 0, 8, H}, 0, 6, y), 0.7f) << y;  // its window starts at 6
        EXPECT_EQ(value_at(Rect{6, 0, 8, H}, 2, 6, y), 0.7f);
        EXPECT_EQ(value_at(Rect{2, 0, 8, H}, 2, 6, y), 0.7f);
        EXPECT_EQ(value_at(Rect{0, 0, 4, H}, 0, 3, y), 0.0f);  // two rings away at reach 1: left alone
    }
}

TEST(EdgeSource, test03_sobel_on_albedo_is_the_same_for_any_split_into_runs) {
    // Dark on the left, light on the right, a one-pixel background column
    // between them at x = 17. The whole image's fill gives that column the
    // dark neighbour's value (the first in ring order), so Sobel finds the
    // step at x = 18; a window starting at x = 17 used to see only the light
    // side and fill it light: no edge there. Sobel 3x3 and 5x5 over the
    // whole image in one call, in tiles of 1 to 11 columns, must agree.
    const int w = 37, h = 9;
    GBuffer g(w, h);
    for (const char* group : {"Z", "albedo", "A"}) g.add_group(group);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool covered = x != 17;
            g.plane("Z").at(x, y) = covered ? 1.0f : INFINITY;
            g.plane("A").at(x, y) = covered ? 1.0f : 0.0f;
            for (const char* c : {"albedo.R", "albedo.G", "albedo.B"})
                g.plane(c).at(x, y) = covered ? (x < 17 ? 0.2f : 0.9f) : 0.0f;
        }
    Frame frame;
    RenderContext ctx{frame.scene, frame.camera, make_frame_view(g, frame.raster), w, h, 1, &frame.report};
    for (int size : {3, 5}) {
        const auto sobel = make<SobelEdges>({{"source", "albedo"}, {"size", size}, {"threshold", 0.05}});
        Plane whole(w, h, -1.0f);
        sobel->detect(ctx, Rect{0, 0, w, h}, whole);
        for (int step : {1, 2, 3, 4, 5, 11}) {
            Plane tiled(w, h, -1.0f);
            for (int x0 = 0; x0 < w; x0 += step) sobel->detect(ctx, Rect{x0, 0, std::min(w, x0 + step), h}, tiled);
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x)
                    ASSERT_EQ(tiled.at(x, y), whole.at(x, y)) << "size " << size << " step " << step << " at " << x
                                                              << "," << y;
        }
    }
}
