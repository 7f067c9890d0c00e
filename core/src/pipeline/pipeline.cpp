// The render pipeline: a pull graph from the outputs back to the rasterizer.
//
//   outputs <- composite <- shader fill, edge masks, object-space lines
//   shader / edges <- G-buffer channel groups <- rasterizer
//
// The rasterizer is asked for the union of the groups the active plugins
// read (plus the ones asked for as AOVs); shading and image-space filtering
// run only on tiles with geometry (for filters: geometry within their radius).
#include "toonkit/pipeline.h"

#include "toonkit/centre_lines.h"
#include "toonkit/stroke_builder.h"
#include "toonkit/compositor.h"
#include "toonkit/error.h"
#include "toonkit/plugin_host.h"
#include "toonkit/raster.h"
#include "toonkit/registry.h"
#include "toonkit/shading.h"

#include "composite/box_filter.h"
#include "memory/pixel_pool.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <optional>

namespace toonkit {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

void check_options(const RenderOptions& o) {
    auto bad = [](const std::string& what) { throw Error("render options: " + what); };
    if (o.width <= 0 || o.height <= 0)
        bad("image size " + std::to_string(o.width) + "x" + std::to_string(o.height) + " must be positive");
    if (o.width > kMaxImageSide || o.height > kMaxImageSide)
        bad("image size " + std::to_string(o.width) + "x" + std::to_string(o.height) + " exceeds the largest side " +
            std::to_string(kMaxImageSide));
    if (o.ssaa < 1 || o.ssaa > 8) bad("ssaa " + std::to_string(o.ssaa) + " must be in [1, 8]");
    const int64_t working = int64_t(o.width) * o.ssaa * int64_t(o.height) * o.ssaa;
    if (working > kMaxWorkingPixels)
        bad("image " + std::to_string(o.width) + "x" + std::to_string(o.height) + " at ssaa " + std::to_string(o.ssaa) +
            " needs " + std::to_string(working) + " working pixels, more than the " +
            std::to_string(kMaxWorkingPixels) + " whose buffers fit in memory");
    if (o.threads < 0) bad("threads must be >= 0");
    for (const auto& g : o.extra_groups)
        if (!is_channel_group(g)) bad("unknown channel group '" + g + "'");
}

// The tiles of a working image a plugin runs on (those with geometry within
// its radius), and the rest, which it is not called for.
struct TileSplit {
    std::vector<Rect> near, far;
};

// Neighbouring tiles a radius (in pixels) can touch.
int tile_reach(int radius) { return (radius + kTileSize - 1) / kTileSize; }

TileSplit tiles_near_geometry(const RasterStats& raster, int width, int height, int radius) {
    TileSplit out;
    const int reach = tile_reach(radius);
    for (int ty = 0; ty < raster.tiles_y; ++ty)
        for (int tx = 0; tx < raster.tiles_x; ++tx) {
            bool near = false;
            for (int dy = -reach; dy <= reach && !near; ++dy)
                for (int dx = -reach; dx <= reach && !near; ++dx) {
                    const int x = tx + dx, y = ty + dy;
                    if (x >= 0 && y >= 0 && x < raster.tiles_x && y < raster.tiles_y)
                        near = raster.tile_has_geometry[size_t(y) * raster.tiles_x + x] != 0;
                }
            (near ? out.near : out.far)
                .push_back(Rect{tx * kTileSize, ty * kTileSize, std::min(width, (tx + 1) * kTileSize),
                                std::min(height, (ty + 1) * kTileSize)});
        }
    return out;
}

// The tiles a plugin runs on: those near geometry when it is tiled, else the
// whole image as one.
TileSplit plugin_tiles(const PluginInfo& info, const RasterStats& raster, int width, int height, int radius) {
    if (info.tiling == Tiling::PerTile) return tiles_near_geometry(raster, width, height, radius);
    TileSplit whole;
    whole.near.push_back(Rect{0, 0, width, height});
    return whole;
}

// Tiles next to each other along a tile row, merged into one rect of at most
// kRunTiles tiles: an edge detector then filters a run of tiles at once, so
// what it pays per call (its window, the kernels' row set-up) is paid per
// run, and its rows are long for the vector loops. The cap keeps what the
// detectors of a batch read around a run (a 5x5 Sobel on Nv: three planes of
// 36 rows, plus Z) within a core's 1 MiB L2, so the second detector finds Z
// there (run_plugins); it also gives the threads more, smaller tasks to
// balance. Runs and batching together beat either alone
// (docs/performance.md, "Plugin SDK").
// `tiles` in row-major order, as above.
constexpr int kRunTiles = 16;

std::vector<Rect> tile_runs(const std::vector<Rect>& tiles) {
    std::vector<Rect> runs;
    for (const Rect& t : tiles) {
        if (!runs.empty() && runs.back().y0 == t.y0 && runs.back().x1 == t.x0 &&
            runs.back().width() < kRunTiles * kTileSize)
            runs.back().x1 = t.x1;
        else
            runs.push_back(t);
    }
    return runs;
}

// A plugin's output buffer: `channels` floats per pixel, rows of `width`
// pixels. It comes from the pixel pool with a previous frame's values in it.
struct PluginOutput {
    float* data;
    int width;
    int channels;

    float* row(int y, const Rect& r) const {
        return data + (size_t(y) * size_t(width) + size_t(r.x0)) * size_t(channels);
    }
    void clear(const Rect& r) const {
        for (int y = r.y0; y < r.y1; ++y) std::fill_n(row(y, r), size_t(r.width()) * size_t(channels), 0.0f);
    }
    // Whether `r` holds a NaN or an infinity. These have every exponent bit
    // set: one OR of the flags per row (integer, so GCC vectorizes it).
    bool has_nonfinite(const Rect& r) const {
        const size_t n = size_t(r.width()) * size_t(channels);
        for (int y = r.y0; y < r.y1; ++y) {
            const float* v = row(y, r);
            uint32_t nonfinite = 0;
            for (size_t k = 0; k < n; ++k)
                nonfinite |= uint32_t((std::bit_cast<uint32_t>(v[k]) & 0x7f800000u) == 0x7f800000u);
            if (nonfinite) return true;
        }
        return false;
    }
};

// One plugin's calls over a set of rects: its output buffer, its name (for
// errors) and the call itself.
struct PluginCall {
    PluginOutput out;
    std::string plugin;
    const char* what;  // "shade", "detect"
    std::function<void(const Rect&)> call;
};

// Calls every plugin of `calls` on every rect of `runs`, in parallel over the
// rects; on each rect the plugins run one after the other in one task, so
// what they all read of the G-buffer there (Z, for one) comes from memory
// once and from the cache after. Each plugin's rect is cleared to 0 just
// before its call (a plugin sees 0 wherever it writes nothing, as on a new
// buffer) and checked just after, while its pixels are still in this core's
// cache; the rects of `idle` are only cleared. Exceptions are carried to the
// caller (the first one wins).
//
// The check is the plugin boundary's, like its exceptions: a NaN or an
// infinity a shader or an edge detector wrote would otherwise reach the image
// and the EXR silently. The error names the plugin, the pixel and the value:
// of the first plugin (in the list's order) that wrote one, at the first rect
// (in the list's order) where it did. An exception from any of them is
// reported before any bad value.
void run_plugins(const std::vector<PluginCall>& calls, const std::vector<Rect>& runs,
                 const std::vector<Rect>& idle) {
    std::vector<std::atomic<size_t>> first_bad(calls.size());
    for (auto& f : first_bad) f.store(runs.size());
    tbb::parallel_for(size_t(0), runs.size() + idle.size(), [&](size_t i) {
        if (i >= runs.size()) {
            for (const PluginCall& c : calls) c.out.clear(idle[i - runs.size()]);
            return;
        }
        for (size_t k = 0; k < calls.size(); ++k) {
            const PluginCall& c = calls[k];
            c.out.clear(runs[i]);
            c.call(runs[i]);
            if (!c.out.has_nonfinite(runs[i])) continue;
            size_t seen = first_bad[k].load();
            while (i < seen && !first_bad[k].compare_exchange_weak(seen, i)) {
            }
        }
    });
    for (size_t k = 0; k < calls.size(); ++k) {
        const size_t bad = first_bad[k].load();
        if (bad == runs.size()) continue;
        const PluginOutput& out = calls[k].out;
        const Rect& r = runs[bad];
        for (int y = r.y0; y < r.y1; ++y)
            for (int x = r.x0; x < r.x1; ++x)
                for (int c = 0; c < out.channels; ++c) {
                    const float v = out.row(y, r)[size_t(x - r.x0) * size_t(out.channels) + size_t(c)];
                    if (!std::isfinite(v))
                        throw Error("plugin '" + calls[k].plugin + "': " + calls[k].what + " wrote " +
                                    std::to_string(v) + " at pixel (" + std::to_string(x) + ", " +
                                    std::to_string(y) + ")");
                }
    }
}

std::vector<std::string> sorted_groups(const ChannelSet& s) {
    std::vector<std::string> out;
    for (const auto& g : channel_groups())
        if (s.count(g)) out.push_back(g);
    return out;
}

// A plugin may refuse values its parameter table allows (a ramp texture
// that cannot be read, a size the schema cannot express): its message then
// names the style file and the JSON path, like the parser's.
std::unique_ptr<PluginInstance> create_named(const PluginHandle& handle, const PluginUse& use,
                                             const std::string& source) {
    try {
        return handle.create(use.params);
    } catch (const ParamError& e) {
        throw Error(source + ": " + use.path + "." + e.parameter() + ": " + e.message());
    } catch (const Error& e) {
        throw Error(source + ": " + use.path + ": " + e.what());
    }
}

// An image-space detector's EdgeResponse, checked: a plugin's mistake is
// named here, not found as odd lines.
EdgeResponse checked_response(PluginInstance& instance, const std::string& label) {
    EdgeResponse r = instance.response();
    if (!r.strength) return r;
    if (!(r.threshold >= 0.0f) || !std::isfinite(r.threshold) || !(r.low > 0.0f && r.low <= 1.0f))
        throw Error(label + ": response: the threshold must be >= 0 (0: auto) and low in (0, 1]; got threshold " +
                    std::to_string(r.threshold) + ", low " + std::to_string(r.low));
    if (r.source.empty()) r.source = label.substr(label.find(':') + 1);
    return r;
}

// A detector's raw look from its strength (EdgeResponse::raw), in place.
void strength_to_mask(Plane& strength, float threshold, RawMask raw) {
    const float inv = 1.0f / threshold;
    tbb::parallel_for(tbb::blocked_range<int>(0, strength.height(), 16), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            float* s = strength.row(y);
            for (int x = 0; x < strength.width(); ++x) {
                const float q = s[x] * inv;
                s[x] = raw == RawMask::Step ? (q >= 1.0f ? 1.0f : 0.0f) : std::min(q * q, 1.0f);
            }
        }
    });
}

Frame render_in_arena(const Scene& scene, const Style& style, const RenderOptions& options, Registry& registry) {
    Frame frame;
    Stats& stats = frame.stats;
    const int W = options.width * options.ssaa, H = options.height * options.ssaa;
    const Camera camera = choose_camera(scene, options.camera, float(options.width) / float(options.height));

    // Instantiate the plugins and pull their channel groups.
    auto t0 = Clock::now();
    const PluginHandle& shader_handle =
        registry.get(style.shader.plugin, style.source + ": shader.plugin", PluginKind::Shader);
    auto shader = create_named(shader_handle, style.shader, style.source);
    ChannelSet shader_reads = shader_handle.reads(style.shader.params);

    struct ActiveEdge {
        const PluginHandle* handle;
        std::unique_ptr<PluginInstance> instance;
        ChannelSet reads;
        std::string label;
        EdgeResponse response;  // image-space detectors'
    };
    std::vector<ActiveEdge> edges;
    for (size_t i = 0; i < style.edges.size(); ++i) {
        const PluginUse& use = style.edges[i];
        const PluginHandle& h =
            registry.get(use.plugin, style.source + ": " + use.path + ".plugin", PluginKind::Edge);
        ActiveEdge e{&h, create_named(h, use, style.source), h.reads(use.params),
                     "edge[" + std::to_string(i) + "]:" + use.plugin, {}};
        if (h.info().output == EdgeOutput::Image) e.response = checked_response(*e.instance, e.label);
        edges.push_back(std::move(e));
    }
    ChannelSet groups = shader_reads;
    for (const auto& e : edges) groups.insert(e.reads.begin(), e.reads.end());
    groups.insert(options.extra_groups.begin(), options.extra_groups.end());
    // What the loader's cleanup of the meshes did, when it did something.
    for (const auto& [name, count] :
         {std::pair{"mesh_triangles_dropped_degenerate", scene.cleanup.dropped_degenerate},
          {"mesh_triangles_dropped_out_of_range", scene.cleanup.dropped_out_of_range},
          {"mesh_normals_computed", scene.cleanup.normals_computed},
          {"mesh_normals_repaired", scene.cleanup.normals_repaired}})
        if (count) stats.add_counter(name, int64_t(count));
    groups.insert("A");
    groups.insert("Z");
    for (const auto& g : channel_groups())
        if (!groups.count(g)) stats.skips.push_back({"raster: " + g, "no active plugin or output reads it"});
    // The rasterizer samples a texture only for materials that have one.
    if (groups.count("albedo") && !scene.has_textures())
        stats.skips.push_back({"raster: texture sampling", "no material in the scene has a texture"});
    stats.add_time("setup", ms_since(t0));

    // Rasterize.
    t0 = Clock::now();
    RasterOptions ro;
    ro.width = W;
    ro.height = H;
    ro.groups = groups;
    ro.motion = options.motion;
    // NdotL comes from N and Z after the rasterizer.
    const bool light_cosines = groups.count("NdotL") != 0;
    if (light_cosines) ro.groups.insert("N");
    RasterStats raster;
    GBuffer gbuffer = rasterize_gbuffer(scene, camera, ro, &raster);
    if (light_cosines) gbuffer.planes()["NdotL"] = light_cosine_plane(gbuffer, scene, CameraProjection(camera, W, H));
    stats.add_time("raster", ms_since(t0));
    stats.add_counter("triangles", int64_t(raster.triangles_in));
    stats.add_counter("triangles_culled", int64_t(raster.triangles_culled));
    stats.add_counter("triangles_clipped", int64_t(raster.triangles_clipped));
    stats.add_counter("pixels_covered", int64_t(raster.pixels_covered));
    stats.add_counter("tiles_total", int64_t(raster.tiles_total));
    stats.add_counter("tiles_empty", int64_t(raster.tiles_empty));
    int64_t channels_written = 0;
    for (const auto& g : groups) channels_written += int64_t(channels_of(g).size());
    stats.add_counter("channels_written", channels_written);
    stats.graph.push_back({"raster", {"scene", "camera"}, sorted_groups(groups), true, ""});

    PassReport report;
    RenderContext ctx{scene, camera, make_frame_view(gbuffer, raster), W, H, options.ssaa, &report};
    // Hidden lines only when a line set draws them.
    for (const LineSet& set : style.line_sets) ctx.max_qi = std::max(ctx.max_qi, set.select.qi_max);

    // Shade.
    t0 = Clock::now();
    ImageRGBA fill = reusable_image(W, H);
    bool fill_is_tiled = false;  // the fill holds values only in tiles with geometry
    {
        shader->prepare(ctx);
        const TileSplit tiles = plugin_tiles(shader_handle.info(), raster, W, H, 0);
        // The fill's tiles without geometry are left as they are, not
        // cleared: the compositor is told where the shader ran (fill_tiles
        // below) and reads black elsewhere: on a mesh that leaves much of the
        // frame empty, most of the fill is neither written nor read back.
        run_plugins({{{fill.data(), W, 4}, style.shader.plugin, "shade",
                      [&](const Rect& tile) { shader->shade(ctx, tile, fill); }}},
                    tiles.near, {});
        fill_is_tiled = shader_handle.info().tiling == Tiling::PerTile;
        stats.add_counter("shader_tiles_run", int64_t(tiles.near.size()));
        stats.add_counter("shader_tiles_skipped", int64_t(tiles.far.size()));
        if (!tiles.far.empty())
            stats.skips.push_back({"shader: " + std::to_string(tiles.far.size()) + " tiles", "no geometry"});
        stats.add_counter("pixels_shaded", int64_t(raster.pixels_covered));
    }
    stats.graph.push_back({"shader:" + style.shader.plugin, sorted_groups(shader_reads), {"fill"}, true, ""});
    stats.add_time("shade", ms_since(t0));

    // Edges.
    t0 = Clock::now();
    std::vector<Plane> masks;
    std::vector<std::string> mask_names;
    std::vector<Polyline> lines;
    // Image-space detectors that run on the same tiles (the same radius, in
    // tiles) run together, rect by rect (run_plugins); object-space ones run
    // as they come. Masks keep the style's order.
    struct Batch {
        TileSplit tiles;
        std::vector<Rect> runs;
        std::vector<size_t> edges, masks;  // indices into `edges` and `masks`
    };
    std::map<int, Batch> batches;  // by tiles reached (-1: untiled, the whole image)
    // What each detector gives the AOVs, in the style's order: its mask, its
    // polylines (drawn into a mask at resolve), or nothing (skipped: zeros).
    // The plane of edges[i] is edges.<i>_<plugin> whatever the others are.
    struct DetectorOutput {
        std::string name;
        std::optional<size_t> mask;                          // into `masks`
        std::optional<std::pair<size_t, size_t>> polylines;  // [begin, end) of `lines`
        const std::vector<Rect>* regions = nullptr;          // where the mask was written (its batch's runs)
    };
    std::vector<DetectorOutput> outputs;
    for (size_t i = 0; i < edges.size(); ++i) {
        auto& e = edges[i];
        const PluginInfo& info = e.handle->info();
        const std::string name = "edges." + std::to_string(i) + "_" + info.name;
        outputs.push_back({name, std::nullopt, std::nullopt});
        if (auto why = e.instance->skip_reason(ctx)) {
            stats.skips.push_back({e.label, *why});
            stats.graph.push_back({e.label, sorted_groups(e.reads), {}, false, *why});
            continue;
        }
        e.instance->prepare(ctx);
        if (info.output == EdgeOutput::Lines) {
            std::vector<Polyline> mine;
            e.instance->lines(ctx, mine);
            stats.add_counter(e.label + ".polylines", int64_t(mine.size()));
            outputs.back().polylines = std::pair{lines.size(), lines.size() + mine.size()};
            lines.insert(lines.end(), std::make_move_iterator(mine.begin()), std::make_move_iterator(mine.end()));
            stats.graph.push_back({e.label, sorted_groups(e.reads), {"lines"}, true, ""});
            continue;
        }
        const int radius = std::max(info.radius, 0);
        auto [it, added] = batches.try_emplace(info.tiling == Tiling::PerTile ? tile_reach(radius) : -1);
        Batch& batch = it->second;
        if (added) {
            batch.tiles = plugin_tiles(info, raster, W, H, radius);
            batch.runs = tile_runs(batch.tiles.near);  // one whole-image rect stays one
        }
        batch.edges.push_back(i);
        batch.masks.push_back(masks.size());
        outputs.back().mask = masks.size();
        outputs.back().regions = &batch.runs;
        stats.graph.push_back({e.label, sorted_groups(e.reads), {name}, true, ""});
        masks.push_back(reusable_plane(W, H));
        mask_names.push_back(name);
    }
    for (auto& [reach, batch] : batches) {
        std::vector<PluginCall> calls;
        for (size_t k = 0; k < batch.edges.size(); ++k) {
            auto& e = edges[batch.edges[k]];
            Plane& mask = masks[batch.masks[k]];
            calls.push_back({{mask.data(), W, 1}, e.handle->info().name, "detect",
                             [&e, &mask, &ctx](const Rect& run) { e.instance->detect(ctx, run, mask); }});
            stats.add_counter(e.label + ".tiles_run", int64_t(batch.tiles.near.size()));
            stats.add_counter(e.label + ".tiles_skipped", int64_t(batch.tiles.far.size()));
        }
        run_plugins(calls, batch.runs, batch.tiles.far);
    }
    stats.add_time("edges", ms_since(t0));

    // Strengths finished: thresholds set from the frame, centre lines traced
    // or masks made (docs/design.md, "Centre lines"). Each detector's work is
    // its own plane's, so the detectors run side by side (much of a
    // detector's tracing is sequential); their results are then taken in the
    // style's order.
    t0 = Clock::now();
    std::vector<uint8_t> mask_drawn(masks.size(), 1);
    struct Finished {
        bool automatic = false, none = false, traced = false;
        float threshold = 0.0f;
        std::vector<Polyline> lines;
        CentreLineStats stats;
    };
    std::vector<size_t> to_finish;
    for (size_t i = 0; i < edges.size(); ++i)
        if (outputs[i].mask && edges[i].response.strength) to_finish.push_back(i);
    std::vector<Finished> finished(to_finish.size());
    tbb::parallel_for(size_t(0), to_finish.size(), [&](size_t k) {
        const size_t i = to_finish[k];
        const EdgeResponse& r = edges[i].response;
        Plane& strength = masks[*outputs[i].mask];
        Finished& f = finished[k];
        f.threshold = r.threshold;
        if (f.threshold == 0.0f) {
            f.automatic = true;
            f.threshold = otsu_threshold(strength, gbuffer.plane("Z"), *outputs[i].regions);
        }
        if (!(f.threshold > 0.0f)) {
            f.none = true;  // nothing on the surfaces varies: no line
            std::fill(strength.data(), strength.data() + size_t(W) * size_t(H), 0.0f);
        } else if (!r.thin) {
            strength_to_mask(strength, f.threshold, r.raw);
        } else {
            CentreLineOptions co;
            co.high = f.threshold;
            co.low = r.low * f.threshold;
            co.simplify_px = style.simplify * float(options.ssaa);
            co.spur_px = 2.0f * float(options.ssaa);
            co.gap_px = 3.0f * float(options.ssaa);
            f.lines = centre_lines(strength, co, r.source, &f.stats, *outputs[i].regions);
            f.traced = true;
        }
    });
    for (size_t k = 0; k < to_finish.size(); ++k) {
        const size_t i = to_finish[k];
        Finished& f = finished[k];
        const std::string& label = edges[i].label;
        if (f.automatic) stats.add_value(label + ".threshold", f.threshold);
        if (f.none) stats.skips.push_back({label + ": lines", "threshold \"auto\" found no strength above 0"});
        if (!edges[i].response.thin) continue;  // a mask, drawn as masks are
        if (f.traced) {
            stats.add_counter(label + ".polylines", int64_t(f.lines.size()));
            stats.add_counter(label + ".centre_pixels", f.stats.centre);
        }
        mask_drawn[*outputs[i].mask] = 0;
        outputs[i].mask.reset();
        outputs[i].polylines = std::pair{lines.size(), lines.size() + f.lines.size()};
        lines.insert(lines.end(), std::make_move_iterator(f.lines.begin()), std::make_move_iterator(f.lines.end()));
    }
    for (size_t i = 0; i < outputs.size(); ++i)
        if (outputs[i].polylines)
            for (size_t k = outputs[i].polylines->first; k < outputs[i].polylines->second; ++k)
                lines[k].detector = int(i);
    stats.add_time("lines", ms_since(t0));

    // Strokes: each line set's selection of the lines, styled
    // (stroke_builder.h), and the masks it draws.
    t0 = Clock::now();
    StrokeFrame sf;
    sf.scene = &scene;
    sf.output_height = options.height;
    sf.ssaa = options.ssaa;
    for (const auto& e : style.edges) sf.detector_plugins.push_back(e.plugin);
    std::vector<LineSetStrokes> sets;
    size_t stroke_count = 0;
    for (const LineSet& set : style.line_sets) {
        sets.push_back(build_line_set(set, lines, sf));
        // A mask has no geometry: a set draws it when its selection takes
        // the detector's type and asks nothing of objects, materials or
        // hidden lines.
        if (set.select.qi_min == 0 && set.select.objects.empty() && set.select.materials.empty())
            for (size_t i = 0; i < outputs.size(); ++i)
                if (outputs[i].mask && mask_drawn[*outputs[i].mask] &&
                    selects_type(set.select, edges[i].response.source, style.edges[i].plugin))
                    sets.back().masks.push_back(&masks[*outputs[i].mask]);
        stroke_count += sets.back().strokes.size();
    }
    stats.add_counter("strokes", int64_t(stroke_count));
    stats.add_time("strokes", ms_since(t0));

    // Composite and filter down.
    t0 = Clock::now();
    CompositeInput ci;
    ci.fill = &fill;
    if (fill_is_tiled) ci.fill_tiles = &raster.tile_has_geometry;
    ci.coverage = &gbuffer.plane("A");
    ci.line_sets = &sets;
    ci.background = style.background;
    // In place: the fill is not read after this.
    composite(ci, fill);
    frame.image = downsample(std::move(fill), options.ssaa);
    std::vector<std::string> composite_reads{"fill", "A"};
    for (size_t k = 0; k < masks.size(); ++k)
        if (mask_drawn[k]) composite_reads.push_back(mask_names[k]);
    if (stroke_count) composite_reads.push_back("strokes");
    stats.graph.push_back({"composite", composite_reads, {"image"}, true, ""});
    stats.add_time("composite", ms_since(t0));

    // AOVs at output resolution.
    t0 = Clock::now();
    if (options.aovs) {
        frame.aovs = options.ssaa > 1 ? resolve_gbuffer(gbuffer, options.ssaa) : std::move(gbuffer);
        // A detector that gave lines (object-space, or image-space centre
        // lines) has its lines' coverage as the compositor drew them
        // (capsules of the line width) for a mask, so every detector's mask
        // tells where its lines are in the image.
        for (const DetectorOutput& out : outputs) {
            Plane plane;
            if (out.mask) {
                plane = box_downsample(masks[*out.mask], options.ssaa);
            } else if (out.polylines) {
                // Its strokes as the line sets drew them, all sets together.
                std::vector<Stroke> mine;
                bool antialias = true;
                const int detector = int(&out - outputs.data());
                for (const LineSetStrokes& set : sets)
                    for (const Stroke& s : set.strokes)
                        if (s.detector == detector) {
                            mine.push_back(s);
                            antialias = set.antialias;
                        }
                plane = box_downsample(stroke_coverage(mine, W, H, antialias), options.ssaa);
            } else {
                plane = Plane(options.width, options.height, 0.0f);
            }
            frame.aovs.planes()[out.name] = std::move(plane);
        }
    } else {
        stats.skips.push_back({"resolve", "no AOV output asked for"});
    }
    const float inv = 1.0f / float(options.ssaa);
    for (auto& l : lines) {
        for (auto& p : l.points) p *= inv;
        frame.lines.push_back(std::move(l));
    }
    for (LineSetStrokes& set : sets) {
        set.masks.clear();
        set.mask_width *= inv;
        for (Stroke& s : set.strokes) {
            for (auto& p : s.points) p *= inv;
            for (float& w : s.width) w *= inv;
        }
    }
    frame.strokes = std::move(sets);
    stats.add_time("resolve", ms_since(t0));

    frame.signed_fill = report.signed_fill();
    for (const auto& [what, why] : report.skips()) stats.skips.push_back({what, why});
    for (const auto& [name, value] : report.counters()) stats.add_counter(name, value);
    return frame;
}

}  // namespace

Camera choose_camera(const Scene& scene, const std::string& name, float aspect) {
    if (!name.empty()) {
        // By the camera's own name or by its node's: Blender users know the
        // camera object's name, which the exporter gives the node.
        std::string names;
        for (const auto& c : scene.cameras)
            if (c.name == name) return c;
        for (const auto& c : scene.cameras) {
            if (c.node_name == name) return c;
            names += (names.empty() ? "'" : ", '") + c.name + "'";
            if (!c.node_name.empty() && c.node_name != c.name) names += " (node '" + c.node_name + "')";
        }
        throw Error(scene.source + ": no camera named '" + name + "' (cameras: " +
                    (names.empty() ? std::string("none") : names) + ")");
    }
    if (!scene.cameras.empty()) return scene.cameras.front();
    return scene.framing_camera(aspect);
}

std::vector<std::pair<std::string, const Plane*>> aov_channels(const Frame& frame) {
    std::vector<std::pair<std::string, const Plane*>> channels;
    for (const auto& g : channel_groups())
        for (const auto& c : channels_of(g))
            if (frame.aovs.has(c)) channels.push_back({c, &frame.aovs.plane(c)});
    for (const auto& [name, plane] : frame.aovs.planes())
        if (name.rfind("edges.", 0) == 0) channels.push_back({name, &plane});
    return channels;
}

Frame render(const Scene& scene, const Style& style, const RenderOptions& options, Registry& registry) {
    check_options(options);
    scene.check_renderable();
    if (options.threads > 0) {
        tbb::task_arena arena(options.threads);
        Frame frame;
        arena.execute([&] { frame = render_in_arena(scene, style, options, registry); });
        return frame;
    }
    return render_in_arena(scene, style, options, registry);
}

}  // namespace toonkit
