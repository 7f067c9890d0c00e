// The sources of the image-space edge plugins (edge_source.h).
#include "toonkit/edge_source.h"

#include "toonkit/error.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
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

bool fills_background(EdgeSource source) { return source == EdgeSource::Albedo || source == EdgeSource::Uv; }

// Materials a scene draws (indices into Scene::materials).
std::set<uint32_t> drawn_materials(const Scene& scene) {
    std::set<uint32_t> used;
    for (const Instance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size()) continue;
        const Mesh& mesh = scene.meshes[instance.mesh];
        if (mesh.triangle_materials.empty())
            used.insert(instance.material);
        else
            used.insert(mesh.triangle_materials.begin(), mesh.triangle_materials.end());
    }
    return used;
}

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
        for (uint32_t m : drawn_materials(scene)) {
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

    if (source == EdgeSource::Depth) {
        // min() maps +inf to FLT_MAX before the log: the background becomes
        // ln(FLT_MAX), finite. Z <= 0 cannot come from the rasterizer (the
        // near plane clips); it is held at FLT_MIN so the log stays finite.
        Plane log_depth(w, h);
        for (int y = 0; y < h; ++y) {
            const float* z = depth.row(a.y0 + y) + a.x0;
            float* out = log_depth.row(y);
            for (int x = 0; x < w; ++x) out[x] = std::log(std::clamp(z[x], FLT_MIN, FLT_MAX));
        }
        window.planes.push_back(std::move(log_depth));
        return window;
    }

    const std::vector<std::string>& channels = channels_of(group_of(source));
    std::vector<Plane> planes;
    for (const std::string& channel : channels) {
        const Plane& full = gbuffer.plane(channel);
        Plane part(w, h);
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
        // read from the tile); farther ones are read by no tile pixel.
        const int reach = std::max(margin, 1);
        for (int y = 0; y < h; ++y) {
            const float* z = depth.row(a.y0 + y) + a.x0;
            for (int x = 0; x < w; ++x) {
                if (z[x] < INFINITY) continue;
                bool found = false;
                for (int r = 1; r <= reach && !found; ++r) {
                    for (int dy = -r; dy <= r && !found; ++dy) {
                        for (int dx = -r; dx <= r && !found; ++dx) {
                            if (std::max(std::abs(dx), std::abs(dy)) != r) continue;
                            const int sx = x + dx, sy = y + dy;
                            if (sx < 0 || sy < 0 || sx >= w || sy >= h) continue;
                            if (!(depth.at(a.x0 + sx, a.y0 + sy) < INFINITY)) continue;
                            for (Plane& p : planes) p.at(x, y) = p.at(sx, sy);
                            found = true;
                        }
                    }
                }
            }
        }
    }
    if (options.grey && planes.size() == 3) {
        Plane grey(w, h);
        for (size_t i = 0; i < size_t(w) * h; ++i)
            grey.data()[i] = luma(planes[0].data()[i], planes[1].data()[i], planes[2].data()[i]);
        window.planes.push_back(std::move(grey));
    } else {
        window.planes = std::move(planes);
    }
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
