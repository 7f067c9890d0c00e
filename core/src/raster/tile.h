// raster/tile.h: the tile pass's buffers (visibility, channels, pending
// normals, coverage), shared by tiles.cpp and its AVX-512 kernels
// (tiles_avx512.cpp).
#pragma once

#include "raster/rasterizer.h"

#pragma GCC visibility push(hidden)

namespace toonkit::raster_internal {

// One tile's channel values, kTileSize floats a row, computed pixel by pixel
// and then copied to the planes one plane at a time. Writing one pixel of
// every plane at once is several times slower: the planes are 2 MiB-aligned,
// so a pixel's values all fall in one cache set. The odd channel stride
// keeps them apart here.
struct TileChannels {
    static constexpr int kStride = kTileSize * kTileSize + 16;
    alignas(16) float values[kChannelCount][kStride];

    // `o` with each plane replaced by this tile's buffer for it (not
    // initialized: the tile pass writes every pixel of it).
    Outputs view_of(const Outputs& o) {
        Outputs local = o;
        int k = 0;
        for_each_plane(local, [&](float*& p) {
            if (p) p = values[k];
            ++k;
        });
        return local;
    }
};

// A tile's visibility buffer: per pixel the nearest triangle so far (an index
// into the tile's list of them), its depth and its perspective-correct
// barycentrics of corners 1 and 2. The spare entries at the end let
// cover_small load and store a quad of two by two pixels from any pixel of
// the last row (the lanes past the box are written back unchanged).
struct TileVisibility {
    static constexpr uint32_t kNone = UINT32_MAX;
    static constexpr int kSize = kTileSize * kTileSize + kTileSize + 2;
    alignas(16) float depth[kSize];
    alignas(16) float u1[kSize];
    alignas(16) float u2[kSize];
    alignas(16) uint32_t visible[kSize];

    void clear() {
        std::fill(std::begin(depth), std::end(depth), kDepthBackground);
        std::fill(std::begin(visible), std::end(visible), kNone);
    }
};

// A tile's interpolated object-space normals, left for finish_normals.
struct PendingNormals {
    static constexpr uint32_t kNone = UINT32_MAX;
    alignas(16) float x[kTileSize * kTileSize];
    alignas(16) float y[kTileSize * kTileSize];
    alignas(16) float z[kTileSize * kTileSize];
    alignas(16) uint32_t instance[kTileSize * kTileSize];  // kNone: nothing pending (background, or done)
    alignas(16) uint32_t sign[kTileSize * kTileSize];      // the float sign bit where the normal is flipped
                                                           // (stale where nothing is pending)

    void clear() { std::fill(std::begin(instance), std::end(instance), kNone); }
};

// The channels whose value is the same at every covered pixel of a tile: all
// its triangles are one instance's, of one material (no triangle materials),
// so its ids are; without a texture its albedo is; without UVs in the mesh
// its UVs are (0). write_coverage writes them, a register at a time, instead
// of the pixel loop.
struct TileConstants {
    bool albedo = false, uv = false, id = false;
    bool motion = false;  // no FrameMotion: 0 everywhere
    float albedo_value[3] = {}, id_value[2] = {};
};

// What write_coverage finds: per row of the tile, a bit per covered pixel
// (bit x - x0), how many there are, and the range of their depths.
struct TileCoverage {
    uint32_t row_covered[kTileSize];
    size_t covered = 0;
    float z_min = std::numeric_limits<float>::infinity(), z_max = -std::numeric_limits<float>::infinity();
};
static_assert(kTileSize <= 32, "a row of a tile is a 32-bit mask");

// For write_coverage: every plane after Z and A (for_each_plane's order),
// with the value its covered pixels get, or none (the pixel loop writes them).
struct CoveragePlanes {
    int count = 0;
    float* plane[kChannelCount];
    bool constant[kChannelCount];  // covered pixels get `value`
    float value[kChannelCount];
};

#if defined(TOONKIT_HAVE_AVX512)
// store_row and fill_row (tiles.cpp) a cache line per store.
TOONKIT_AVX512 void store_row_avx512(float* dst, const float* src, int n);
TOONKIT_AVX512 void fill_row_avx512(float* dst, float value, int n);
// write_coverage_portable (tiles.cpp) sixteen pixels at a time.
TOONKIT_AVX512 TileCoverage write_coverage_avx512(const TileVisibility& vis, const Outputs& o, const CoveragePlanes& c,
                                                   int rows);
#endif

}  // namespace toonkit::raster_internal

#pragma GCC visibility pop
