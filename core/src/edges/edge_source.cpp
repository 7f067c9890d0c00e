// The sources of the image-space edge plugins (edge_source.h).
#include "toonkit/edge_source.h"

#include "toonkit/error.h"
#include "toonkit/filters.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <memory>
#include <set>

namespace toonkit {

namespace {

const char* group_of(EdgeSource source) {
    switch (source) {
        case EdgeSource::Depth: return "Z";
        case EdgeSource::ViewNormal: return "Nv";
        case EdgeSource::WorldNormal: return "N";
        case EdgeSource::Albedo: return "albedo";
        case EdgeSource::Uv: return "uv";
        case EdgeSource::NormalMap: return "N";
    }
    return "Z";
}

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define TOONKIT_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define TOONKIT_VECTOR_CLONES
#endif

// out = ln(clamp(z, FLT_MIN, FLT_MAX)) over a row, in a form GCC vectorizes
// (libm's logf, called once per pixel, was most of the time of a depth edge):
// Cephes' logf, z = 2^e m with m in [sqrt(1/2), sqrt(2)), ln m by its
// polynomial in f = m - 1, e ln 2 added in two parts, the clamp and the NaN
// test done on the bits (float compares and selects there keep GCC from
// vectorizing the loop). Within 2 ulp of std::log
// (tests/cpp/plugins/edges/test_image_edges.cpp checks it over every binade);
// a NaN stays NaN.
TOONKIT_VECTOR_CLONES
void log_depth_row(const float* __restrict z, int n, float* __restrict out) {
    for (int i = 0; i < n; ++i) {
        const int32_t raw = std::bit_cast<int32_t>(z[i]);
        // Positive floats order as their bits do: the clamp in integers.
        const uint32_t bits = uint32_t(std::min(std::max(raw, int32_t(0x00800000)), int32_t(0x7f7fffff)));
        const float m1 = std::bit_cast<float>((bits & 0x007fffffu) | 0x3f800000u);  // [1, 2)
        const uint32_t hi = uint32_t(m1 > 1.41421356f);
        const float m = std::bit_cast<float>(std::bit_cast<uint32_t>(m1) - (hi << 23));
        const float e = float(int(bits >> 23) - 127 + int(hi));
        const float f = m - 1.0f;
        const float f2 = f * f;
        float p = 7.0376836292e-2f;
        p = p * f - 1.1514610310e-1f;
        p = p * f + 1.1676998740e-1f;
        p = p * f - 1.2420140846e-1f;
        p = p * f + 1.4249322787e-1f;
        p = p * f - 1.6668057665e-1f;
        p = p * f + 2.0000714765e-1f;
        p = p * f - 2.4999993993e-1f;
        p = p * f + 3.3333331174e-1f;
        float y = p * f * f2;
        y += -2.12194440e-4f * e;
        y += -0.5f * f2;
        const float ln = (f + y) + 0.693359375f * e;
        const int32_t nan = int32_t((raw & 0x7fffffff) > 0x7f800000);  // 1 for a NaN
        out[i] = std::bit_cast<float>((std::bit_cast<int32_t>(ln) & (nan - 1)) | (raw & -nan));
    }
}


// The planes of the windows, kept by each thread: a window is made per run of
// tiles (some 60 000 pixels), and a new plane each time cost an allocation
// and a zero fill that the window then overwrote. A slot is reused once the
// window that had it is gone (its reference is the only one left).
constexpr int kWindowSlots = 4;  // the most a window holds: three channels and their grey

Plane window_plane(int slot, int w, int h) {
    thread_local std::shared_ptr<PixelStorage> kept[kWindowSlots];
    std::shared_ptr<PixelStorage>& k = kept[slot];
    const size_t n = size_t(w) * size_t(h);
    if (!k || k.use_count() > 1 || k->size() < n) k = std::make_shared<PixelStorage>(n);
    return Plane(w, h, k);
}

// ln Z over the window, row by row, the next row prefetched.
void log_depth_rows(const Plane& depth, const Rect& a, Plane& out) {
    for (int y = 0; y < a.height(); ++y) {
        if (y + 1 < a.height())
            prefetch_values(depth.row(a.y0 + y + 1) + a.x0, a.width());
        log_depth_row(depth.row(a.y0 + y) + a.x0, a.width(), out.row(y));
    }
}

bool fills_background(EdgeSource source) { return source == EdgeSource::Albedo || source == EdgeSource::Uv; }

}  // namespace

const std::vector<std::string>& edge_source_names() {
    static const std::vector<std::string> names{"Z", "Nv", "N", "albedo", "uv", "normal_map"};
    return names;
}

EdgeSource parse_edge_source(const std::string& name, const std::string& place) {
    const auto& names = edge_source_names();
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end())
        throw Error(located("", place,
                            "unknown edge source '" + name +
                                "'; known: Z, Nv, N, albedo, uv, normal_map"));
    return EdgeSource(it - names.begin());
}

const std::string& edge_source_name(EdgeSource source) { return edge_source_names()[size_t(source)]; }

int edge_source_channel_count(EdgeSource source) {
    switch (source) {
        case EdgeSource::Depth: return 1;
        case EdgeSource::Uv: return 2;
        default: return 3;
    }
}

ChannelSet edge_source_groups(EdgeSource source) { return {"Z", group_of(source)}; }

std::optional<std::string> edge_source_constant_reason(EdgeSource source, const Scene& scene) {
    if (source == EdgeSource::Albedo) {
        if (scene.has_textures()) return std::nullopt;
        std::set<std::array<float, 3>> colours;
        for (uint32_t m : scene.drawn_materials()) {
            const Vec4 c = m < scene.materials.size() ? scene.materials[m].base_color : Vec4(1.0f);
            colours.insert({c.x, c.y, c.z});
        }
        if (colours.size() <= 1) return "albedo cannot vary: no textures and one material colour";
    }
    if (source == EdgeSource::Uv) {
        for (const Instance& instance : scene.instances)
            if (instance.mesh < scene.meshes.size() && !scene.meshes[instance.mesh].uvs.empty())
                return std::nullopt;
        return "uv cannot vary: no mesh has texture coordinates";
    }
    return std::nullopt;
}

EdgeWindow make_edge_window(const GBuffer& gbuffer, const EdgeSourceOptions& options, const Rect& tile, int margin) {
    const EdgeSource source = options.source;
    for (const std::string& group : edge_source_groups(source))
        if (!gbuffer.has_group(group))
            throw Error(located("", "edge source '" + edge_source_name(source) + "'",
                                "the G-buffer has no '" + group + "' channels"));
    EdgeWindow window;
    window.area = Rect{std::max(tile.x0 - margin, 0), std::max(tile.y0 - margin, 0),
                       std::min(tile.x1 + margin, gbuffer.width()), std::min(tile.y1 + margin, gbuffer.height())};
    window.tile = Rect{tile.x0 - window.area.x0, tile.y0 - window.area.y0, tile.x1 - window.area.x0,
                       tile.y1 - window.area.y0};
    const Rect& a = window.area;
    const int w = a.width(), h = a.height();
    const Plane& depth = gbuffer.plane("Z");
    const std::vector<std::string>& channels = channels_of(group_of(source));

    if ((source == EdgeSource::ViewNormal || source == EdgeSource::WorldNormal) && !options.grey) {
        // The normal as stored: the kernels read the G-buffer around the tile.
        window.area = Rect{0, 0, gbuffer.width(), gbuffer.height()};
        window.tile = tile;
        for (const std::string& channel : channels) window.sources.push_back(&gbuffer.plane(channel));
        return window;
    }

    if (source == EdgeSource::Depth) {
        // min() maps +inf to FLT_MAX before the log: the background becomes
        // ln(FLT_MAX), finite. Z <= 0 cannot come from the rasterizer (the
        // near plane clips); it is held at FLT_MIN so the log stays finite.
        Plane log_depth = window_plane(0, w, h);
        log_depth_rows(depth, a, log_depth);
        window.planes.push_back(std::move(log_depth));
        window.sources.push_back(&window.planes.back());
        return window;
    }

    std::vector<Plane> planes;
    for (const std::string& channel : channels) {
        const Plane& full = gbuffer.plane(channel);
        Plane part = window_plane(int(planes.size()), w, h);
        for (int y = 0; y < h; ++y) std::copy_n(full.row(a.y0 + y) + a.x0, w, part.row(y));
        planes.push_back(std::move(part));
    }
    if (source == EdgeSource::NormalMap) {
        for (size_t i = 0; i < size_t(w) * h; ++i) {
            const Vec3 n = light_normal_map(Vec3(planes[0].data()[i], planes[1].data()[i], planes[2].data()[i]),
                                            options.normal_map_mode);
            planes[0].data()[i] = n.x;
            planes[1].data()[i] = n.y;
            planes[2].data()[i] = n.z;
        }
    }
    if (fills_background(source)) {
        // Each background pixel takes the nearest covered pixel's value
        // (Chebyshev rings out to the margin, which is as far as the kernels
        // read from the tile; farther ones are read by no tile pixel; the
        // first in ring order among equally near ones). The search reads the
        // whole G-buffer, not the window: a pixel at the window's edge then
        // gets the value it gets in any other window, so a tile's lines do
        // not depend on how its tiles were merged into runs (which follows
        // the geometry elsewhere in the row) or on the thread count.
        const int reach = std::max(margin, 1);
        std::vector<const Plane*> full;
        for (const std::string& channel : channels) full.push_back(&gbuffer.plane(channel));
        const int gw = gbuffer.width(), gh = gbuffer.height();
        for (int y = 0; y < h; ++y) {
            const int gy = a.y0 + y;
            const float* z = depth.row(gy) + a.x0;
            for (int x = 0; x < w; ++x) {
                if (z[x] < INFINITY) continue;
                const int gx = a.x0 + x;
                bool found = false;
                for (int r = 1; r <= reach && !found; ++r) {
                    for (int dy = -r; dy <= r && !found; ++dy) {
                        for (int dx = -r; dx <= r && !found; ++dx) {
                            if (std::max(std::abs(dx), std::abs(dy)) != r) continue;
                            const int sx = gx + dx, sy = gy + dy;
                            if (sx < 0 || sy < 0 || sx >= gw || sy >= gh) continue;
                            if (!(depth.at(sx, sy) < INFINITY)) continue;
                            for (size_t k = 0; k < planes.size(); ++k) planes[k].at(x, y) = full[k]->at(sx, sy);
                            found = true;
                        }
                    }
                }
            }
        }
    }
    if (options.grey && planes.size() == 3) {
        Plane grey = window_plane(3, w, h);
        for (size_t i = 0; i < size_t(w) * h; ++i)
            grey.data()[i] = luma(planes[0].data()[i], planes[1].data()[i], planes[2].data()[i]);
        window.planes.push_back(std::move(grey));
    } else {
        window.planes = std::move(planes);
    }
    for (const Plane& p : window.planes) window.sources.push_back(&p);
    return window;
}

void mask_background(const GBuffer& gbuffer, const Rect& tile, Plane& out) {
    const Plane& depth = gbuffer.plane("Z");
    for (int y = tile.y0; y < tile.y1; ++y) {
        const float* z = depth.row(y);
        float* o = out.row(y);
        for (int x = tile.x0; x < tile.x1; ++x) o[x] = z[x] < INFINITY ? o[x] : 0.0f;
    }
}

}  // namespace toonkit
