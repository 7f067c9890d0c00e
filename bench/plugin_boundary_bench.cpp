// bench_plugin_boundary: what the plugin boundary costs (issue 3). The same
// Sobel detector, over the same tiles of the same 1920x1080 G-buffer, called
// two ways, with their runs interleaved:
//   direct  the plugin's class compiled into this program (TOONKIT_PLUGIN_STATIC,
//           as the unit tests build it), created and called with no boundary;
//   plugin  found by the registry, loaded with dlopen, created and called
//           through the entry table (the exception guard on every call) and
//           the host's PluginInstance, as the pipeline calls it.
// Both run the tiles on one thread (the per-call cost, without the
// scheduler's noise) and in parallel (as the pipeline runs them).
//
//   bench_plugin_boundary [--scene teapot|PATH] [--size WxH] [--runs N] [--json OUT]
#define TOONKIT_PLUGIN_STATIC
#include "../plugins/edges/sobel.cpp"

#include "bench_util.h"

#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/plugin_host.h"
#include "toonkit/registry.h"

#include <tbb/parallel_for.h>

#include <cstdio>
#include <cstring>
#include <sstream>

using namespace toonkit;
using namespace toonkit::bench;

int main(int argc, char** argv) {
    Args args(argc, argv, "bench_plugin_boundary [--scene teapot|PATH] [--size WxH] [--runs N] [--json OUT]");
    const std::string scene_spec = args.value("--scene", "teapot");
    const std::string size = args.value("--size", "1920x1080");
    const int runs = args.integer("--runs", 21);
    const std::string out_path = args.value("--json", "");
    args.finish();
    int w = 0, h = 0;
    args.size(size, w, h);

    Json result;
    result["benchmark"] = "plugin_boundary";
    result["load_1min_at_start"] = load_average_1min();
    result["scene"] = scene_spec;
    result["width"] = w;
    result["height"] = h;
    Json rows = Json::array();
    try {
        const Scene scene = scene_spec == "teapot" ? make_teapot_scene() : load_scene(scene_spec);
        const Camera camera = choose_camera(scene, "", float(w) / float(h));
        RasterOptions ro;
        ro.width = w;
        ro.height = h;
        ro.groups = {"Z", "Nv", "A"};
        RasterStats raster;
        const GBuffer gbuffer = rasterize_gbuffer(scene, camera, ro, &raster);
        PassReport report;
        const RenderContext ctx{scene, camera, make_frame_view(gbuffer, raster), w, h, 1, &report};
        std::vector<Rect> tiles;  // every tile, so both sides do the whole frame
        for (int y = 0; y < h; y += kTileSize)
            for (int x = 0; x < w; x += kTileSize)
                tiles.push_back(Rect{x, y, std::min(w, x + kTileSize), std::min(h, y + kTileSize)});

        const PluginHandle& handle = Registry::global().get("sobel");
        result["plugin_path"] = handle.path();
        struct Case {
            const char* source;
            int size;
        };
        for (const Case c : {Case{"Z", 3}, Case{"Nv", 5}}) {
            Params params = default_params(SobelEdges::info().params);
            params.set("source", std::string(c.source));
            params.set("size", int64_t(c.size));
            auto direct = SobelEdges::create(params);
            auto plugin = handle.create(params);
            // Both sides write the same plane while timed: with a plane each,
            // where the two landed (their cache sets against the inputs')
            // showed as an "overhead" that swung either way from run to run.
            Plane out(w, h), direct_out(w, h), plugin_out(w, h);
            Json row;
            row["source"] = c.source;
            row["size"] = c.size;
            row["tiles"] = tiles.size();
            for (const bool parallel : {false, true}) {
                auto over_tiles = [&](auto&& detect) {
                    if (parallel)
                        tbb::parallel_for(size_t(0), tiles.size(), [&](size_t i) { detect(tiles[i]); });
                    else
                        for (const Rect& t : tiles) detect(t);
                };
                std::vector<double> d_ms, p_ms;
                time_interleaved(
                    runs, 2, [&] { over_tiles([&](const Rect& t) { direct->detect(ctx, t, out); }); },
                    [&] { over_tiles([&](const Rect& t) { plugin->detect(ctx, t, out); }); }, d_ms, p_ms);
                // A boundary that changed the result would make the timing
                // meaningless: one more untimed pass each, into planes of their own.
                over_tiles([&](const Rect& t) { direct->detect(ctx, t, direct_out); });
                over_tiles([&](const Rect& t) { plugin->detect(ctx, t, plugin_out); });
                const bool same = std::memcmp(direct_out.data(), plugin_out.data(), direct_out.size() * sizeof(float)) == 0;
                std::vector<double> pair_ratio;
                for (size_t i = 0; i < d_ms.size(); ++i) pair_ratio.push_back(p_ms[i] / d_ms[i]);
                const double overhead = (median(p_ms) / median(d_ms) - 1.0) * 100.0;
                Json side;
                side["direct"] = summary(d_ms);
                side["plugin"] = summary(p_ms);
                side["overhead_percent_of_medians"] = overhead;
                side["overhead_percent_median_of_pairs"] = (median(pair_ratio) - 1.0) * 100.0;
                side["outputs_identical"] = same;
                row[parallel ? "tiles_parallel" : "one_thread"] = side;
                std::fprintf(stderr,
                             "sobel %s %dx%d, %zu tiles, %s: direct %.3f ms, plugin %.3f ms: overhead %+.2f%% "
                             "(median of pair ratios %+.2f%%)%s\n",
                             c.source, c.size, c.size, tiles.size(), parallel ? "in parallel" : "one thread",
                             median(d_ms), median(p_ms), overhead, (median(pair_ratio) - 1.0) * 100.0,
                             same ? "" : "  OUTPUTS DIFFER");
            }
            rows.push_back(row);
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_plugin_boundary: %s\n", e.what());
        return 1;
    }
    result["rows"] = rows;
    result["load_1min_at_end"] = load_average_1min();
    emit(result, out_path);
    return 0;
}
