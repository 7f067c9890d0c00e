// shader_frame.h: a G-buffer and RenderContext made by hand, for the shader
// plugins' unit tests (each test file includes one plugin's .cpp with
// TOONKIT_PLUGIN_STATIC and builds it directly).
#pragma once

#include "plugin/param_validation.h"
#include "tests/cpp/support/tile_depths.h"
#include "toonkit/plugin_host.h"

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace toonkit::shader_test {

// Written into every output pixel before shading, so a test can tell the
// pixels a shader left alone (the background) from the ones it wrote.
constexpr float kUntouched = -7.0f;

struct ShaderFrame {
    Scene scene;
    Camera camera;
    GBuffer gbuffer;
    RasterStats raster;
    // Behind a pointer so that a frame can be returned by value.
    std::unique_ptr<PassReport> report = std::make_unique<PassReport>();
    int width, height;

    // Every channel group allocated at its background value. The camera is
    // orthographic, at (0, 0, 10) looking down -Z, 2 units high: the eye
    // direction is +Z everywhere and Z = 10 - world z.
    ShaderFrame(int w, int h) : gbuffer(w, h), width(w), height(h) {
        for (const std::string& group : channel_groups()) gbuffer.add_group(group);
        camera.type = Camera::Type::Orthographic;
        camera.ymag = 1.0f;
        camera.znear = 0.1f;
        camera.zfar = 100.0f;
        camera.camera_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, 10.0f));
        scene.materials.push_back(Material{});
        raster.tiles_x = (w + kTileSize - 1) / kTileSize;
        raster.tiles_y = (h + kTileSize - 1) / kTileSize;
        raster.tiles_total = size_t(raster.tiles_x * raster.tiles_y);
        raster.tile_has_geometry.assign(raster.tiles_total, 1);
    }

    // The context of the frame as it is now (the depth ranges the
    // rasterizer would report measured from the planes).
    RenderContext context() {
        test_support::measure_tile_depths(gbuffer, raster);
        return RenderContext{scene, camera, make_frame_view(gbuffer, raster), width, height, 1, report.get()};
    }

    void set3(const std::string& group, const char* a, const char* b, const char* c, int x, int y, Vec3 v) {
        gbuffer.plane(group + a).at(x, y) = v.x;
        gbuffer.plane(group + b).at(x, y) = v.y;
        gbuffer.plane(group + c).at(x, y) = v.z;
    }
    // A covered pixel: world normal n (also written as the camera-space one:
    // the camera is not rotated), albedo, view depth z, material index 0.
    void cover(int x, int y, Vec3 n, Vec3 albedo = Vec3(1.0f), float z = 5.0f) {
        set3("N", ".X", ".Y", ".Z", x, y, n);
        set3("Nv", ".X", ".Y", ".Z", x, y, n);
        set3("albedo", ".R", ".G", ".B", x, y, albedo);
        gbuffer.plane("Z").at(x, y) = z;
        gbuffer.plane("A").at(x, y) = 1.0f;
        gbuffer.plane("id.object").at(x, y) = 1.0f;
        gbuffer.plane("id.material").at(x, y) = float(material_id(0));
    }

    void add_directional_light(Vec3 to_light, Vec3 colour = Vec3(1.0f)) {
        Light l;
        l.type = Light::Type::Directional;
        l.direction = -glm::normalize(to_light);
        l.color = colour;
        scene.lights.push_back(l);
    }
};

// prepare() then shade() over the frame in tiles of `tile` pixels, as the
// pipeline does.
template <typename S>
ImageRGBA shade_frame(S& shader, ShaderFrame& frame, int tile = kTileSize) {
    ImageRGBA out(frame.width, frame.height);
    std::fill(out.data(), out.data() + size_t(frame.width) * frame.height * 4, kUntouched);
    const RenderContext ctx = frame.context();
    shader.prepare(ctx);
    for (int y0 = 0; y0 < frame.height; y0 += tile)
        for (int x0 = 0; x0 < frame.width; x0 += tile)
            shader.shade(ctx, Rect{x0, y0, std::min(x0 + tile, frame.width), std::min(y0 + tile, frame.height)},
                         out);
    return out;
}

inline Vec3 rgb(const ImageRGBA& image, int x, int y) {
    const float* p = image.pixel(x, y);
    return Vec3(p[0], p[1], p[2]);
}

inline bool all_finite(const ImageRGBA& image) {
    const size_t n = size_t(image.width()) * image.height() * 4;
    return std::all_of(image.data(), image.data() + n, [](float v) { return std::isfinite(v); });
}

// validate_params' problems for a style object given as JSON text.
inline std::vector<std::string> problems_for(const std::vector<ParamSpec>& specs, const std::string& json_text) {
    std::vector<std::string> problems;
    validate_params(specs, nlohmann::json::parse(json_text), "shader", problems);
    return problems;
}

// A unit normal with the given z (N.L for a light along +Z), in the XZ plane.
inline Vec3 normal_with_z(float z) { return Vec3(std::sqrt(std::max(0.0f, 1.0f - z * z)), 0.0f, z); }

}  // namespace toonkit::shader_test
