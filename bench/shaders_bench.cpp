// bench_shaders: each shader plugin's cost per megapixel on a real 1920x1080
// G-buffer (the teapot, the dragon), for the figures of issue 4, and the
// share of the slowest one in a whole frame rendered through the pipeline.
//
//   bench_shaders [--scene teapot|PATH]... [--size WxH] [--runs N] [--json OUT]
//
// Each plugin's class is compiled in (TOONKIT_PLUGIN_STATIC) and run as the
// pipeline runs it: prepare() once, then shade() per 32x32 tile, both on one
// thread (the cost per core) and over TBB's threads. prepare() is timed on
// its own (toon's shadows build their Embree BVH there on a scene's first
// frame, and keep it for the next: both are timed).
#define TOONKIT_PLUGIN_STATIC
#include "plugins/shaders/depth_map.cpp"
#include "plugins/shaders/flat.cpp"
#include "plugins/shaders/normal_map.cpp"
#include "plugins/shaders/phong.cpp"
#include "plugins/shaders/toon.cpp"

#include "bench_util.h"

#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/plugin_host.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <cstdio>
#include <functional>

using namespace toonkit;
using namespace toonkit::bench;

namespace {

struct Case {
    std::string name;
    std::function<std::unique_ptr<Shader>()> make;
};

template <typename S>
std::function<std::unique_ptr<Shader>()> maker(std::function<void(Params&)> tweak = {}) {
    return [tweak] {
        Params p = default_params(S::info().params);
        if (tweak) tweak(p);
        return std::unique_ptr<Shader>(S::create(p));
    };
}

std::vector<Case> cases() {
    return {
        {"toon", maker<ToonShader>()},
        {"toon+specular", maker<ToonShader>([](Params& p) { p.set("specular", true); })},
        {"toon+shadows", maker<ToonShader>([](Params& p) { p.set("shadows", true); })},
        {"flat", maker<FlatShader>()},
        {"phong", maker<PhongShader>()},
        {"depth_map", maker<DepthMapShader>()},
        {"normal_map", maker<NormalMapShader>()},
    };
}

std::vector<Rect> tiles_of(int w, int h) {
    std::vector<Rect> tiles;
    for (int y = 0; y < h; y += kTileSize)
        for (int x = 0; x < w; x += kTileSize)
            tiles.push_back(Rect{x, y, std::min(x + kTileSize, w), std::min(y + kTileSize, h)});
    return tiles;
}

}  // namespace

int main(int argc, char** argv) try {
    Args args(argc, argv, "bench_shaders [--scene teapot|PATH]... [--size WxH] [--runs N] [--json OUT]");
    std::vector<std::string> scenes = args.values("--scene");
    if (scenes.empty()) scenes = {"teapot", std::string(TOONKIT_SOURCE_DIR) + "/reference/meshes/dragon_871k.ply"};
    const std::string size = args.value("--size", "1920x1080");
    const int runs = args.integer("--runs", 7);
    const std::string json_out = args.value("--json", "");
    args.finish();
    int width = 0, height = 0;
    if (std::sscanf(size.c_str(), "%dx%d", &width, &height) != 2 || width <= 0 || height <= 0)
        args.fail("--size: '" + size + "' is not WxH");
    const double megapixels = double(width) * height / 1e6;

    Json result;
    result["size"] = size;
    result["threads"] = tbb::info::default_concurrency();
    result["load_average_1min"] = load_average_1min();
    Json per_scene = Json::array();
    for (const std::string& spec : scenes) {
        const Scene scene = spec == "teapot" ? make_teapot_scene() : load_scene(spec);
        const Camera camera = choose_camera(scene, "", float(width) / float(height));
        RasterOptions options;
        options.width = width;
        options.height = height;
        for (const std::string& g : all_aov_groups(false))
            if (is_rasterized(g)) options.groups.insert(g);
        RasterStats raster;
        const GBuffer gbuffer = rasterize_gbuffer(scene, camera, options, &raster);
        const std::vector<Rect> tiles = tiles_of(width, height);
        ImageRGBA out(width, height);

        Json s;
        s["scene"] = spec;
        s["triangles"] = scene.triangle_count();
        s["pixels_covered"] = raster.pixels_covered;
        Json shaders = Json::object();
        double slowest_ms = 0.0;
        std::string slowest;
        for (const Case& c : cases()) {
            std::unique_ptr<Shader> shader = c.make();
            PassReport report;
            const RenderContext ctx{scene, camera, make_frame_view(gbuffer, raster), width, height, 1, &report};
            // toon's shadows keep their Embree structure from frame to frame
            // (RaySceneCache): prepare is timed both building it afresh
            // each run and, as later frames of a scene run it, keeping it.
            const bool keeps_occluders = c.name == "toon+shadows";
            std::vector<double> building_ms;
            if (keeps_occluders)
                building_ms = time_runs(runs, 1, [&] {
                    RaySceneCache::global().clear();
                    shader->prepare(ctx);
                });
            const auto prepare_ms = time_runs(runs, 1, [&] { shader->prepare(ctx); });
            // Tiles with no geometry are skipped, as the pipeline skips them.
            auto shade_tile = [&](size_t i) {
                if (raster.tile_has_geometry.empty() || raster.tile_has_geometry[i]) shader->shade(ctx, tiles[i], out);
            };
            const auto serial_ms = time_runs(runs, 1, [&] {
                for (size_t i = 0; i < tiles.size(); ++i) shade_tile(i);
            });
            const auto parallel_ms =
                time_runs(runs, 1, [&] { tbb::parallel_for(size_t(0), tiles.size(), shade_tile); });
            Json j;
            j["prepare"] = summary(prepare_ms);
            if (keeps_occluders) j["prepare_building_occluders"] = summary(building_ms);
            j["shade_one_thread"] = summary(serial_ms);
            j["shade_all_threads"] = summary(parallel_ms);
            j["one_thread_ms_per_megapixel"] = median(serial_ms) / megapixels;
            j["all_threads_ms_per_megapixel"] = median(parallel_ms) / megapixels;
            // Shaders work on covered pixels only, so this is the cost a
            // frame full of geometry would see.
            j["one_thread_ms_per_covered_megapixel"] =
                raster.pixels_covered ? median(serial_ms) / (double(raster.pixels_covered) / 1e6) : 0.0;
            const double frame_part = median(prepare_ms) + median(parallel_ms);
            if (frame_part > slowest_ms) {
                slowest_ms = frame_part;
                slowest = c.name;
            }
            shaders[c.name] = j;
            std::fprintf(stderr,
                         "%-12s %-14s prepare %7.2f ms  shade %7.2f ms on 1 thread (%6.2f ms/MP, %6.2f ms/covered MP)"
                         "  %7.2f ms on %d threads\n",
                         spec.substr(spec.find_last_of('/') + 1).c_str(), c.name.c_str(), median(prepare_ms),
                         median(serial_ms), median(serial_ms) / megapixels,
                         j["one_thread_ms_per_covered_megapixel"].get<double>(), median(parallel_ms),
                         tbb::info::default_concurrency());
            if (keeps_occluders)
                std::fprintf(stderr, "%-12s %-14s prepare %7.2f ms building the occluders (a scene's first frame)\n",
                             spec.substr(spec.find_last_of('/') + 1).c_str(), c.name.c_str(), median(building_ms));
        }
        s["shaders"] = shaders;
        // The slowest plugin's share of a whole frame: the pipeline rendering
        // the same view with the default style (toon fill and its edges).
        try {
            Registry& registry = Registry::global();
            const Style style = Style::default_style(registry);
            RenderOptions ro;
            ro.width = width;
            ro.height = height;
            const auto frame_ms = time_runs(std::max(3, runs / 2), 1, [&] { render(scene, style, ro, registry); });
            s["default_style_frame"] = summary(frame_ms);
            s["slowest_shader"] = slowest;
            s["slowest_shader_ms"] = slowest_ms;
            s["slowest_share_of_default_frame"] = slowest_ms / median(frame_ms);
            // The default style's own shader is toon+specular.
            for (auto& [name, j] : shaders.items())
                j["share_of_default_frame"] =
                    (j["prepare"]["median_ms"].get<double>() + j["shade_all_threads"]["median_ms"].get<double>()) /
                    median(frame_ms);
            s["shaders"] = shaders;
            std::fprintf(stderr, "%-12s default-style frame %8.2f ms; slowest shader %s %.2f ms = %.1f%% of it\n",
                         spec.substr(spec.find_last_of('/') + 1).c_str(), median(frame_ms), slowest.c_str(), slowest_ms,
                         100.0 * slowest_ms / median(frame_ms));
        } catch (const std::exception& e) {
            s["default_style_frame_error"] = e.what();
            std::fprintf(stderr, "%s: whole frame not measured: %s\n", spec.c_str(), e.what());
        }
        per_scene.push_back(s);
    }
    result["scenes"] = per_scene;
    emit(result, json_out);
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "bench_shaders: %s\n", e.what());
    return 1;
}
