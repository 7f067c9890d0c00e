// bench_kernels: the Sobel kernel of filters.h alone on one float channel,
// and the memory-streaming floor, for issue 8.
//
//   bench_kernels [--scene teapot|PATH] [--size WxH] [--runs N] [--threads N]
//                 [--floor R:W]... [--cold] [--dump OUT.f32] [--json OUT]
//
// The buffer is the scene's depth as the edge plugins filter it (ln Z, the
// background made finite: edge_source.h), so the kernel sees a real frame;
// --dump writes it (raw little-endian float32, row-major) for
// bench/opencv_sobel.py to filter the very same bytes.
//
// The floor: for each --floor R:W, the time to read R float planes and write
// W planes of the frame's size (out_j = sum of the inputs, one pass), over
// row bands in parallel as the stages are. An edge stage reading Nv and Z and
// writing one mask is 4:1; the compositor reading the RGBA fill, A and two
// masks and writing RGBA is 7:4.
//
// What the floor is: the planes are streamed again and again, so a set that
// fits in the last-level cache could be timed from the cache, not from
// memory; the JSON gives the cache's size (as the system reports it: on a
// virtual machine that may be the host's) and whether each floor's bytes fit
// in it. With --cold a buffer of twice that size (64 MiB to 1 GiB) is written
// before each timed run, so every floor is read from memory. (Measured here:
// cold and warm floors differ little, so the warm floor, the one the goals
// compare with, is a memory floor.)
#include "bench_util.h"

#include "toonkit/edge_source.h"
#include "toonkit/filters.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

using namespace toonkit;
using namespace toonkit::bench;

namespace {

// The whole frame as the pipeline hands it to an edge plugin: the tiles of
// kTileSize with geometry near them, merged into runs along each tile row;
// over a frame that is all geometry, a run is a whole row of tiles.
std::vector<Rect> frame_tiles(int w, int h) {
    std::vector<Rect> runs;
    for (int y = 0; y < h; y += kTileSize) runs.push_back(Rect{0, y, w, std::min(h, y + kTileSize)});
    return runs;
}

// Each input read once and each output written once: blocks small enough for
// L1 are summed into a local buffer, then stored to every output.
void stream(const std::vector<Plane>& in, std::vector<Plane>& out) {
    constexpr size_t kBlock = 1024;
    const size_t n = in.front().size();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 15), [&](const tbb::blocked_range<size_t>& r) {
        alignas(64) float sum[kBlock];
        for (size_t b0 = r.begin(); b0 < r.end(); b0 += kBlock) {
            const size_t len = std::min(kBlock, r.end() - b0);
            const float* __restrict a = in[0].data() + b0;
            for (size_t i = 0; i < len; ++i) sum[i] = a[i];
            for (size_t k = 1; k < in.size(); ++k) {
                const float* __restrict b = in[k].data() + b0;
                for (size_t i = 0; i < len; ++i) sum[i] += b[i];
            }
            for (auto& o : out) {
                float* __restrict dst = o.data() + b0;
                for (size_t i = 0; i < len; ++i) dst[i] = sum[i];
            }
        }
    });
}

}  // namespace

int main(int argc, char** argv) {
    Args args(argc, argv,
              "bench_kernels [--scene teapot|PATH] [--size WxH] [--runs N] [--threads N] [--floor R:W]... "
              "[--cold] [--dump OUT.f32] [--json OUT]");
    const std::string scene_spec = args.value("--scene", "teapot");
    const std::string size = args.value("--size", "1920x1080");
    const int runs = args.integer("--runs", 15);
    const int threads = args.integer("--threads", 0);
    std::vector<std::string> floors = args.values("--floor");
    const bool cold = args.flag("--cold");
    const std::string dump = args.value("--dump", "");
    const std::string out_path = args.value("--json", "");
    args.finish();
    int w = 0, h = 0;
    {
        char x = 0;
        std::istringstream in(size);
        if (!(in >> w >> x >> h) || x != 'x' || w <= 0 || h <= 0) args.fail("--size: '" + size + "' is not WxH");
    }
    if (floors.empty()) floors = {"1:1", "4:1", "7:4"};

    Json result;
    result["benchmark"] = "kernels";
    result["load_1min_at_start"] = load_average_1min();
    result["scene"] = scene_spec;
    result["width"] = w;
    result["height"] = h;
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    result["threads"] = threads > 0 ? threads : tbb::info::default_concurrency();
    try {
        const Scene scene = scene_spec == "teapot" ? make_teapot_scene() : load_scene(scene_spec);
        const Camera camera = choose_camera(scene, "", float(w) / float(h));
        RasterOptions ro;
        ro.width = w;
        ro.height = h;
        ro.groups = {"Z", "A"};
        const GBuffer g = rasterize_gbuffer(scene, camera, ro);
        EdgeSourceOptions source;
        source.source = EdgeSource::Depth;
        const Plane src = std::move(make_edge_window(g, source, Rect{0, 0, w, h}, 0).planes.front());
        if (!dump.empty()) {
            std::ofstream out(dump, std::ios::binary);
            out.write(reinterpret_cast<const char*>(src.data()), std::streamsize(src.size() * sizeof(float)));
            if (!out) throw std::runtime_error(dump + ": cannot write");
        }

        const std::vector<Rect> tiles = frame_tiles(w, h);
        const Rect whole{0, 0, w, h};
        Json sobel = Json::object();
        for (int k : {3, 5}) {
            Plane out(w, h);
            // One call over the whole frame on one thread: the kernel's own speed.
            const auto serial = time_runs(runs, 1, [&] { toonkit::sobel(src, whole, k, GradientMagnitude::L1, out); });
            // Tiles in parallel, as the plugin runs it.
            std::vector<double> tiled;
            arena.execute([&] {
                tiled = time_runs(runs, 1, [&] {
                    tbb::parallel_for(size_t(0), tiles.size(), [&](size_t i) {
                        toonkit::sobel(src, tiles[i], k, GradientMagnitude::L1, out);
                    });
                });
            });
            sobel[std::to_string(k) + "x" + std::to_string(k)] = {{"one_thread", summary(serial)},
                                                                  {"tiles_parallel", summary(tiled)}};
            std::fprintf(stderr, "sobel %dx%d on %dx%d: one thread %.3f ms, tiles in parallel %.3f ms\n", k, k, w, h,
                         median(serial), median(tiled));
        }
        result["sobel"] = sobel;

        Json floor = Json::object();
        const long llc = sysconf(_SC_LEVEL3_CACHE_SIZE);
        result["llc_bytes"] = double(std::max(llc, 0L));
        result["floor_cold"] = cold;
        std::vector<char> evict(cold ? size_t(std::clamp(2 * std::max(llc, 0L), 64L << 20, 1L << 30)) : 0);
        for (const auto& spec : floors) {
            int r = 0, wr = 0;
            char colon = 0;
            std::istringstream in(spec);
            if (!(in >> r >> colon >> wr) || colon != ':' || r < 1 || wr < 1)
                args.fail("--floor: '" + spec + "' is not R:W (planes read, planes written)");
            std::vector<Plane> ins, outs;
            for (int i = 0; i < r; ++i) ins.emplace_back(w, h, float(i));
            for (int i = 0; i < wr; ++i) outs.emplace_back(w, h);
            std::vector<double> ms;
            arena.execute([&] {
                if (!cold) {
                    ms = time_runs(runs, 2, [&] { stream(ins, outs); });
                    return;
                }
                for (int i = 0; i < runs + 2; ++i) {
                    std::memset(evict.data(), i & 0xff, evict.size());
                    const auto t0 = Clock::now();
                    stream(ins, outs);
                    if (i >= 2) ms.push_back(ms_since(t0));
                }
            });
            const double bytes = double(r + wr) * double(w) * h * sizeof(float);
            Json f = summary(ms);
            f["bytes"] = bytes;
            f["gb_per_s"] = bytes / (median(ms) * 1e6);
            f["fits_in_llc"] = llc > 0 && bytes <= double(llc);
            floor[spec] = f;
            std::fprintf(stderr, "floor read %d write %d planes%s: %.3f ms (%.1f GB/s)\n", r, wr,
                         cold ? " (cold)" : "", median(ms), bytes / (median(ms) * 1e6));
        }
        result["floor"] = floor;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_kernels: %s\n", e.what());
        return 1;
    }
    result["load_1min_at_end"] = load_average_1min();
    emit(result, out_path);
    return 0;
}
