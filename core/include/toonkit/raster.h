// toonkit/raster.h: the G-buffer rasterizer.
//
// A tiled rasterizer, on edge functions in 24.8 fixed point: triangles are
// transformed to camera space, clipped against the near plane in homogeneous
// space (a triangle crossing it is clipped, never dropped or wrapped behind
// the camera), binned into tiles, and rasterized with a top-left fill rule (a
// mesh that shares edges covers every pixel exactly once) and
// perspective-correct interpolation. The depth test is on linear view depth.
// Tiles run in parallel (TBB), each tile writing only its own pixels, so the
// output is identical for any thread count. The camera model it projects
// with is toonkit/camera.h's.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/motion.h"
#include "toonkit/scene.h"

#include <cstdint>
#include <vector>

namespace toonkit {

constexpr int kTileSize = 32;

struct RasterOptions {
    int width = 640, height = 480;   // of the G-buffer (already multiplied by ssaa)
    // Channel groups to write; "A" and "Z" always come. A group that is not
    // rasterized (is_rasterized: NdotL, which render() works out after the
    // rasterizer) is left out.
    ChannelSet groups;
    int threads = 0;                 // 0: TBB's default
    // Where the processor has AVX-512, some passes use it (the G-buffer is
    // the same bits either way); false keeps to the portable code, to check
    // that or to compare their speeds.
    bool allow_avx512 = true;
    // The poses of the frames before and after, for the motion group
    // (toonkit/motion.h); null: motion is 0 everywhere (a still).
    const FrameMotion* motion = nullptr;
};

struct RasterStats {
    size_t triangles_in = 0;         // after instancing
    size_t triangles_culled = 0;     // back-facing on single-sided materials
    size_t triangles_clipped = 0;    // crossing the near plane
    size_t triangles_outside = 0;    // entirely off screen or behind the camera
    size_t pixels_covered = 0;
    size_t tiles_total = 0;
    size_t tiles_empty = 0;          // no geometry: later stages skip them
    std::vector<uint8_t> tile_has_geometry;  // one per tile, row-major
    // Per tile, row-major: the least and greatest Z of its covered pixels
    // (+inf and -inf where it has none). A shader that scales by the frame's
    // depth range (depth_map) reads them instead of scanning the planes.
    std::vector<float> tile_z_min, tile_z_max;
    int tiles_x = 0, tiles_y = 0;
    bool avx512 = false;             // the passes with an AVX-512 version used it
    // Wall time of each pass (core/src/raster/), in milliseconds.
    double vertices_ms = 0, setup_ms = 0, binning_ms = 0, tiles_ms = 0;
};

GBuffer rasterize_gbuffer(const Scene& scene, const Camera& camera, const RasterOptions& options,
                          RasterStats* stats = nullptr);

// Supersampling resolve: filters an (N*W) x (N*H) G-buffer down to W x H.
// A: mean coverage. Z: minimum over covered samples (the nearest surface in
// the pixel; inf where none). N, Nv: mean of covered samples, renormalized.
// albedo, uv, NdotL: coverage-weighted mean. motion: the same, divided by N (it is
// in pixels). id: the most frequent covered sample's id (ties: the smallest
// id), 0 where nothing is covered.
GBuffer resolve_gbuffer(const GBuffer& big, int factor);

}  // namespace toonkit
