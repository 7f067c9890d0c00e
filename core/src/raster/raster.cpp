// raster.cpp: the tiled G-buffer rasterizer (design in toonkit/raster.h).
//
// Four passes, each parallel (but the third) and each independent of the
// thread count:
//   1. vertices: every instance's vertices to clip space, once per instance;
//   2. setup: triangles in fixed chunks -> clipped, culled, snapped screen
//      triangles (24.8 fixed point), counted per (chunk, tile) and sorted by
//      tile into the chunk's bins, in submission order within a tile;
//   3. binning: every tile's list of ranges, one per chunk with triangles
//      there, in chunk order, so a tile sees its triangles in submission order;
//   4. tiles: coverage and depth into a tile-local visibility buffer (which
//      triangle, which perspective-correct barycentrics), then the requested
//      channels are computed once per covered pixel, never for hidden surfaces,
//      into tile-local buffers written out to the planes one plane at a time
//      (background included: the planes are reused with stale contents).
//      Runs of tiles no triangle reaches get their background in one span
//      per row and plane (fill_empty_tiles).
// Every buffer a frame needs is kept for the next one (Scratch, and the
// planes through GBuffer::add_group_for_overwrite): on this kind of machine a
// fresh page costs more on first touch than the passes spend on it.
#include "toonkit/raster.h"

#include "toonkit/camera.h"

#include "toonkit/error.h"

#include <tbb/blocked_range.h>
#include <tbb/concurrent_vector.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <memory>
#include <mutex>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
// The passes that have an AVX-512 version, compiled for it function by
// function (the rest of the library keeps the baseline instruction set) and
// chosen at run time when the processor has it (has_avx512()).
#define TOONKIT_HAVE_AVX512 1
#define TOONKIT_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,bmi,bmi2,popcnt")))
// GCC 12's AVX-512 headers start some intrinsics from _mm512_undefined_*,
// which -Wuninitialized reports at every use (GCC bug 105593).
#if defined(__clang__)
#define TOONKIT_AVX512_WARNINGS_BEGIN _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"")
#else
#define TOONKIT_AVX512_WARNINGS_BEGIN                                                                                   \
    _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"")                              \
        _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"")
#endif
#define TOONKIT_AVX512_WARNINGS_END _Pragma("GCC diagnostic pop")
#endif
#include <limits>

namespace toonkit {

namespace {

constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixel = 1 << kSubpixelBits;
constexpr int64_t kHalfSubpixel = kSubpixel / 2;
constexpr size_t kChunkTriangles = 16384;
constexpr uint32_t kSetupPrefetch = 32;  // triangles ahead whose corners setup prefetches

// Outcode bits of a clip-space vertex. The frustum bits reject whole
// triangles; near, far and the guard band are the planes that are clipped.
enum : uint32_t {
    kOutNear = 1u << 0,
    kOutFar = 1u << 1,
    kOutRight = 1u << 2,
    kOutLeft = 1u << 3,
    kOutTop = 1u << 4,
    kOutBottom = 1u << 5,
    kOutGuard = 1u << 6,     // outside the guard band on any side
    kOutInvalid = 1u << 7,   // non-finite position
    kRejectMask = kOutNear | kOutFar | kOutRight | kOutLeft | kOutTop | kOutBottom | kOutInvalid,
    kClipMask = kOutNear | kOutFar | kOutGuard,
};

// What setup reads of a vertex, small so that the random reads of a large
// mesh's vertices stay in cache. Vertices of triangles that need clipping
// have their clip-space position computed again (clip_position).
struct ClipVertex {
    int32_t fx, fy;     // snapped pixel position, valid when code has no clip bits
    float zw;           // perspective: 1/depth; orthographic: depth
    uint32_t code;
};

// One instance, as the passes need it.
struct InstanceSetup {
    const Instance* instance = nullptr;
    const Mesh* mesh = nullptr;
    size_t first_triangle = 0;  // global triangle index of its first triangle
    size_t first_vertex = 0;    // into the clip vertex array
    bool mirrored = false;      // negative determinant: winding is reversed
    glm::mat3 normal_to_world{1.0f};
    DMat4 object_to_camera{1.0};
    const Vec3* normals = nullptr;  // the mesh's per-vertex normals, null when it has none
};

// A triangle ready for the tile loop: snapped corners, counter-clockwise in
// pixel space (positive edge functions inside).
struct ScreenTriangle {
    int32_t x[3], y[3];
    float zw[3];
    uint32_t instance;
    uint32_t triangle;  // in its mesh
    uint32_t vertex[3]; // the mesh triangle's vertex indices, copied here so
                        // that the channels need not look them up per pixel
    int32_t corners;    // index into the clipped-corner table, -1 when unclipped
    uint16_t box[4];    // pixel_box clamped to the image: x0, y0, x1, y1 (inclusive)
    uint8_t flip;       // back face of a double-sided material: negate the normal
    uint8_t swapped;    // unclipped: corners 1 and 2 are the mesh's 2 and 1
    uint8_t small;      // spans at most kSmallSpan pixel centres each way (cover_small)
};

// A triangle whose pixel box spans at most this many pixel centres each way
// is at most kSmallSpan + 1 pixels (2^12 subpixels) wide and high, so its edge
// functions at the centres of its box, and of the pixels past its right and
// bottom sides that cover_small's quads reach, stay below 2^26 in magnitude:
// cover_small steps them in 32-bit lanes exactly.
constexpr int kSmallSpan = 15;

using CornerTable = tbb::concurrent_vector<std::array<Vec3, 3>>;

struct PixelBox {
    int x0, y0, x1, y1;  // inclusive pixel range whose centres may be inside
};

// Inlined by force: setup calls it for every front face, and in setup_triangles'
// loop GCC 12 otherwise leaves it a call (about a tenth of the frame).
[[gnu::always_inline]] inline PixelBox pixel_box(const ClipVertex* const v[3]) {
    const int32_t min_x = std::min({v[0]->fx, v[1]->fx, v[2]->fx}), max_x = std::max({v[0]->fx, v[1]->fx, v[2]->fx});
    const int32_t min_y = std::min({v[0]->fy, v[1]->fy, v[2]->fy}), max_y = std::max({v[0]->fy, v[1]->fy, v[2]->fy});
    // Pixel x's centre is x * 256 + 128; >> is a floor division for negatives.
    return {int((min_x - kHalfSubpixel + kSubpixel - 1) >> kSubpixelBits),
            int((min_y - kHalfSubpixel + kSubpixel - 1) >> kSubpixelBits),
            int((max_x - kHalfSubpixel) >> kSubpixelBits), int((max_y - kHalfSubpixel) >> kSubpixelBits)};
}

// Rounds half away from zero, like llround, without the libm call (the
// guard band keeps the value far inside the int32 range).
int32_t snap(double pixel) {
    const double s = pixel * double(kSubpixel);
    return int32_t(s >= 0.0 ? s + 0.5 : s - 0.5);
}

// The three edge functions of a counter-clockwise snapped triangle at pixel
// centres, stepped a pixel at a time. Edge i runs from corner i+1 to corner
// i+2 and is positive inside. Top-left rule: a centre exactly on an edge
// belongs to the triangle only for top edges (horizontal, interior below)
// and left edges (going up in y-down space); the others need a strictly
// positive value, so `value` holds the edge function minus that bias and a
// centre is covered when all three are >= 0.
struct EdgeFunctions {
    int64_t step_x[3], step_y[3];  // change of `value` one pixel right, one pixel down
    int64_t bias[3];
    int64_t value[3];              // at the centre of pixel (px, py), minus bias

    [[gnu::always_inline]] EdgeFunctions(const int32_t x[3], const int32_t y[3], int px, int py) {
        const int64_t cx = int64_t(px) * kSubpixel + kHalfSubpixel, cy = int64_t(py) * kSubpixel + kHalfSubpixel;
        for (int e = 0; e < 3; ++e) {
            const int a = (e + 1) % 3, c = (e + 2) % 3;
            const int64_t dx = int64_t(x[c]) - x[a], dy = int64_t(y[c]) - y[a];
            // Bitwise, not short-circuit: whether an edge is top or left is a
            // coin toss the branch predictor loses.
            const bool top_left = (dy < 0) | ((dy == 0) & (dx > 0));
            bias[e] = int64_t(!top_left);
            value[e] = dx * (cy - y[a]) - dy * (cx - x[a]) - bias[e];
            step_x[e] = -dy * kSubpixel;
            step_y[e] = dx * kSubpixel;
        }
    }
};

// The screen triangles setup emits for one chunk, in submission order, before
// they are sorted by tile into the chunk's bins. One per thread, kept (and
// in cache) from chunk to chunk.
class StagedTriangles {
public:
    void clear() { m_size = 0; }
    // Every member of the triangle is assigned by the caller.
    ScreenTriangle& emplace_back() {
        if (m_size == m_triangles.size()) m_triangles.resize(std::max<size_t>(1024, 2 * m_size));
        return m_triangles[m_size++];
    }
    const ScreenTriangle* begin() const { return m_triangles.data(); }
    const ScreenTriangle* end() const { return m_triangles.data() + m_size; }

private:
    std::vector<ScreenTriangle, UninitializedPixelAllocator<ScreenTriangle>> m_triangles;
    size_t m_size = 0;
};

// A chunk's triangles sorted by tile (tile after tile, in submission order
// within a tile), read by the tile pass where they are: copying every tile's
// triangles into one array took 2 of the 24 ms of the 871k dragon's G-buffer
// at 1080p.
using ChunkBins = std::vector<ScreenTriangle, UninitializedPixelAllocator<ScreenTriangle>>;

struct ChunkResult {
    StagedTriangles* triangles = nullptr;  // while setup runs: the thread's staging
    ChunkBins bins;
    // This chunk's row of the (chunk, tile) table: during setup, how many of
    // its triangles reach each tile; after it, where each tile's end in `bins`
    // (a tile's start is the previous tile's end, or 0).
    uint32_t* tile_ends = nullptr;
    size_t culled = 0, clipped = 0, outside = 0;
};

// Some of a tile's triangles: a run of one chunk's bins.
struct TileRange {
    const ScreenTriangle* first;
    uint32_t count;
};

// The planes a tile writes, null where the group was not requested.
struct Outputs {
    float* z = nullptr;
    float* a = nullptr;
    float* n[3] = {};
    float* nv[3] = {};
    float* albedo[3] = {};
    float* uv[2] = {};
    float* id[2] = {};
};

// Every plane pointer of `o` (null ones too), for code that treats them alike.
template <typename O, typename F>
void for_each_plane(O& o, F&& fn) {
    fn(o.z);
    fn(o.a);
    for (auto& p : o.n) fn(p);
    for (auto& p : o.nv) fn(p);
    for (auto& p : o.albedo) fn(p);
    for (auto& p : o.uv) fn(p);
    for (auto& p : o.id) fn(p);
}
constexpr int kChannelCount = 15;

// The background of the k-th plane in for_each_plane's order: Z's is +inf
// (no surface), every other plane's 0. The visibility buffer starts at Z's, so
// that its depth is already the Z plane (write_coverage).
constexpr float kDepthBackground = std::numeric_limits<float>::infinity();
constexpr float kPlaneBackground = 0.0f;
float background_of(int k) { return k == 0 ? kDepthBackground : kPlaneBackground; }

// One tile's channel values, kTileSize floats a row, computed pixel by pixel
// and then copied to the planes one plane at a time. Writing one pixel of
// every plane at once is several times slower: the planes are 2 MiB-aligned,
// so a pixel's 15 values all fall in one cache set. The odd channel stride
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

// Copies n floats to a plane. Streaming stores for the 16-byte aligned part:
// the G-buffer is far larger than the caches, so reading its lines before
// overwriting them (as ordinary stores do) would double the memory traffic.
inline void store_row_portable(float* dst, const float* src, int n) {
#if defined(__SSE2__)
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 15) != 0; ++i) dst[i] = src[i];
    for (; i + 4 <= n; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(src + i));
    for (; i < n; ++i) dst[i] = src[i];
#else
    std::memcpy(dst, src, size_t(n) * sizeof(float));
#endif
}

// Streaming stores are weakly ordered: a tile fences its own before it is done.
inline void end_streaming() {
#if defined(__SSE2__)
    _mm_sfence();
#endif
}

// Sets n floats of a plane to `value`, with streaming stores like store_row_portable.
inline void fill_row_portable(float* dst, float value, int n) {
#if defined(__SSE2__)
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 15) != 0; ++i) dst[i] = value;
    const __m128 v = _mm_set1_ps(value);
    for (; i + 4 <= n; i += 4) _mm_stream_ps(dst + i, v);
    for (; i < n; ++i) dst[i] = value;
#else
    std::fill_n(dst, n, value);
#endif
}

#if defined(TOONKIT_HAVE_AVX512)
// store_row and fill_row a cache line per store where the row is 64-byte
// aligned (every tile's row is: tiles are 128 bytes wide, planes and their
// rows 64-byte aligned), so a streaming store never leaves a line half written.
TOONKIT_AVX512 void store_row_avx512(float* dst, const float* src, int n) {
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 63) != 0; ++i) dst[i] = src[i];
    for (; i + 16 <= n; i += 16) _mm512_stream_ps(dst + i, _mm512_loadu_ps(src + i));
    for (; i < n; ++i) dst[i] = src[i];
}
TOONKIT_AVX512 void fill_row_avx512(float* dst, float value, int n) {
    int i = 0;
    for (; i < n && (reinterpret_cast<uintptr_t>(dst + i) & 63) != 0; ++i) dst[i] = value;
    const __m512 v = _mm512_set1_ps(value);
    for (; i + 16 <= n; i += 16) _mm512_stream_ps(dst + i, v);
    for (; i < n; ++i) dst[i] = value;
}
#endif

// The two above, in AVX-512 where the rasterizer uses it (`avx512`).
inline void store_row(float* dst, const float* src, int n, bool avx512) {
#if defined(TOONKIT_HAVE_AVX512)
    if (avx512) return store_row_avx512(dst, src, n);
#endif
    (void)avx512;
    store_row_portable(dst, src, n);
}
inline void fill_row(float* dst, float value, int n, bool avx512) {
#if defined(TOONKIT_HAVE_AVX512)
    if (avx512) return fill_row_avx512(dst, value, n);
#endif
    (void)avx512;
    fill_row_portable(dst, value, n);
}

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

CoveragePlanes coverage_planes(const Outputs& o, const TileConstants& k) {
    CoveragePlanes c;
    auto add = [&](float* plane, bool constant, float value) {
        if (!plane) return;
        c.plane[c.count] = plane;
        c.constant[c.count] = constant;
        c.value[c.count++] = value;
    };
    for (float* p : o.n) add(p, false, 0.0f);
    for (float* p : o.nv) add(p, false, 0.0f);
    for (int i = 0; i < 3; ++i) add(o.albedo[i], k.albedo, k.albedo_value[i]);
    for (float* p : o.uv) add(p, k.uv, 0.0f);
    for (int i = 0; i < 2; ++i) add(o.id[i], k.id, k.id_value[i]);
    return c;
}

// The part of a tile's channels that does not need its triangles, for `rows`
// rows: Z is the visibility buffer's depth (+inf, Z's background, where
// nothing is), A is coverage, every other plane gets its background (0) where
// nothing is and, where it is constant over the tile, its value where
// something is (background_of). The pixel loop does the rest, at covered
// pixels only.
TileCoverage write_coverage_portable(const TileVisibility& vis, const Outputs& o, const CoveragePlanes& c, int rows) {
    TileCoverage cov;
    for (int y = 0; y < rows; ++y) {
        uint32_t covered = 0;
        for (int x = 0; x < kTileSize; ++x) {
            const int p = y * kTileSize + x;
            const bool is_covered = vis.visible[p] != TileVisibility::kNone;
            const float depth = vis.depth[p];
            o.z[p] = depth;
            o.a[p] = is_covered ? 1.0f : kPlaneBackground;
            if (is_covered) {
                covered |= uint32_t(1) << x;
                cov.z_min = std::min(cov.z_min, depth);
                cov.z_max = std::max(cov.z_max, depth);
            }
            for (int k = 0; k < c.count; ++k)
                if (!is_covered || c.constant[k]) c.plane[k][p] = is_covered ? c.value[k] : kPlaneBackground;
        }
        cov.row_covered[y] = covered;
        cov.covered += size_t(__builtin_popcount(covered));
    }
    return cov;
}

#if defined(TOONKIT_HAVE_AVX512)
TOONKIT_AVX512_WARNINGS_BEGIN
// write_coverage_portable sixteen pixels at a time (minimum and maximum are
// exact, so the same results).
TOONKIT_AVX512 TileCoverage write_coverage_avx512(const TileVisibility& vis, const Outputs& o, const CoveragePlanes& c,
                                                   int rows) {
    static_assert(kTileSize % 16 == 0, "a row of a tile is whole registers");
    TileCoverage cov;
    const __m512i none = _mm512_set1_epi32(int32_t(TileVisibility::kNone));
    const __m512 one = _mm512_set1_ps(1.0f), background = _mm512_set1_ps(kPlaneBackground);
    __m512 z_min = _mm512_set1_ps(cov.z_min), z_max = _mm512_set1_ps(cov.z_max);
    for (int y = 0; y < rows; ++y) {
        uint32_t covered = 0;
        for (int x = 0; x < kTileSize; x += 16) {
            const int p = y * kTileSize + x;
            const __mmask16 is_covered =
                _mm512_cmpneq_epi32_mask(_mm512_loadu_si512(vis.visible + p), none);
            const __m512 depth = _mm512_loadu_ps(vis.depth + p);
            _mm512_storeu_ps(o.z + p, depth);
            _mm512_storeu_ps(o.a + p, _mm512_mask_mov_ps(background, is_covered, one));
            z_min = _mm512_mask_min_ps(z_min, is_covered, z_min, depth);
            z_max = _mm512_mask_max_ps(z_max, is_covered, z_max, depth);
            for (int k = 0; k < c.count; ++k) {
                if (c.constant[k])
                    _mm512_storeu_ps(c.plane[k] + p,
                                     _mm512_mask_mov_ps(background, is_covered, _mm512_set1_ps(c.value[k])));
                else
                    _mm512_mask_storeu_ps(c.plane[k] + p, __mmask16(~is_covered), background);
            }
            covered |= uint32_t(is_covered) << x;
        }
        cov.row_covered[y] = covered;
        cov.covered += size_t(__builtin_popcount(covered));
    }
    cov.z_min = _mm512_reduce_min_ps(z_min);
    cov.z_max = _mm512_reduce_max_ps(z_max);
    return cov;
}
TOONKIT_AVX512_WARNINGS_END
#endif

Outputs outputs_of(GBuffer& g) {
    Outputs o;
    auto get = [&](const char* name) { return g.has(name) ? g.plane(name).data() : nullptr; };
    o.z = get("Z");
    o.a = get("A");
    const char* n[] = {"N.X", "N.Y", "N.Z"};
    const char* nv[] = {"Nv.X", "Nv.Y", "Nv.Z"};
    const char* al[] = {"albedo.R", "albedo.G", "albedo.B"};
    for (int k = 0; k < 3; ++k) {
        o.n[k] = get(n[k]);
        o.nv[k] = get(nv[k]);
        o.albedo[k] = get(al[k]);
    }
    o.uv[0] = get("uv.U");
    o.uv[1] = get("uv.V");
    o.id[0] = get("id.object");
    o.id[1] = get("id.material");
    return o;
}

// What the tile pass finds in one tile, for RasterStats.
struct TileResult {
    size_t covered = 0;
    float z_min = std::numeric_limits<float>::infinity(), z_max = -std::numeric_limits<float>::infinity();
};

// A frame's working memory. Kept between frames (ScratchPool): on a fresh
// allocation every page costs a fault on first touch, which here took longer
// than the passes themselves.
// Arrays sized with resize() are written whole before they are read, so
// they are not zeroed first (UninitializedPixelAllocator).
struct Scratch {
    std::vector<ClipVertex, UninitializedPixelAllocator<ClipVertex>> vertices;
    std::vector<ChunkResult> chunks;
    CornerTable corners;
    // Every tile's ranges, tile after tile, in chunk order; a tile's are
    // ranges[range_start[tile], range_start[tile + 1]).
    std::vector<TileRange> ranges;
    std::vector<size_t> range_start;
    std::vector<uint32_t, PixelAllocator<uint32_t>> tile_ends;  // per (chunk, tile), ChunkResult::tile_ends
    std::vector<TileResult> tile_results;
    std::vector<int> busy_tiles;  // the tiles some triangle reaches
};

// One Scratch per rasterization running at once, reused by later ones.
class ScratchPool {
public:
    std::unique_ptr<Scratch> take() {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (m_free.empty()) return std::make_unique<Scratch>();
        std::unique_ptr<Scratch> s = std::move(m_free.back());
        m_free.pop_back();
        return s;
    }
    void give_back(std::unique_ptr<Scratch> s) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_free.push_back(std::move(s));
    }

private:
    std::mutex m_mutex;
    std::vector<std::unique_ptr<Scratch>> m_free;
};

ScratchPool& scratch_pool() {
    static ScratchPool pool;
    return pool;
}

// Calls fn(tile index) for every tile the triangle's box overlaps.
template <typename F>
void for_each_tile(const ScreenTriangle& t, int tiles_x, F&& fn) {
    const int tx0 = t.box[0] / kTileSize, tx1 = t.box[2] / kTileSize;
    const int ty0 = t.box[1] / kTileSize, ty1 = t.box[3] / kTileSize;
    for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx) fn(size_t(ty) * size_t(tiles_x) + size_t(tx));
}

// What setup reads for every triangle of one instance, fetched once for a
// run of its triangles. Reached through the Rasterizer, the instance and the
// mesh instead, each of these would be loaded again per triangle (after every
// store to a triangle list the compiler cannot assume they are unchanged).
struct SetupRun {
    const InstanceSetup* inst = nullptr;
    uint32_t instance_index = 0;
    const uint32_t* indices = nullptr;             // the mesh's, three per triangle
    const ClipVertex* vertices = nullptr;          // the instance's
    size_t vertex_count = 0;
    const uint32_t* triangle_materials = nullptr;  // null: every triangle has the instance's material
    const Material* materials = nullptr;           // the scene's
    bool instance_double_sided = false;            // the instance material's, when triangle_materials is null
    bool mirrored = false;
    int width = 0, height = 0, tiles_x = 0;

    bool double_sided(uint32_t triangle) const {
        return triangle_materials ? materials[triangle_materials[triangle]].double_sided : instance_double_sided;
    }
};

#if defined(TOONKIT_HAVE_AVX512)
TOONKIT_AVX512_WARNINGS_BEGIN
bool has_avx512() {
    static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                            __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
                            __builtin_cpu_supports("bmi2");
    return yes;
}

// Setup's first tests for 16 triangles at once, triangles [first, first + 16)
// of a run whose double-sidedness is the instance's. The triangles these
// tests drop, and those they count as culled (back faces) or outside (the
// frustum's reject bits), are those setup_triangles' own tests drop and
// count. Returns the others (bit k: triangle first + k), which
// setup_triangles then sets up one by one in order: in the low 16 bits those
// that pass (about half of a closed mesh's), which go to add_triangle and its
// tests; in the high 16 those that need clipping, or the whole block when an
// index is out of range, which go through every test again. So a test here
// that let a triangle through would cost time, never change the output.
// Whether a small triangle faces the camera, and whether its box holds a
// pixel centre, are coin tosses the branch predictor loses; here they are
// lanes of a mask.
TOONKIT_AVX512 uint32_t filter_16(const SetupRun& run, uint32_t first, size_t& culled, size_t& outside) {
    const __m512i* in = reinterpret_cast<const __m512i*>(run.indices + size_t(first) * 3);
    const __m512i a = _mm512_loadu_si512(in), b = _mm512_loadu_si512(in + 1), c = _mm512_loadu_si512(in + 2);
    // Corner k of lane i is index 3i + k of the 48 in a, b, c.
    // Lanes whose element is in a or b come from permutex2var (0-15: a,
    // 16-31: b), the others (3i + k >= 32) from c.
    __m512i idx[3];
    for (int k = 0; k < 3; ++k) {
        const __m512i at =
            _mm512_add_epi32(_mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                                _mm512_set1_epi32(3)),
                             _mm512_set1_epi32(k));
        const __m512i ab = _mm512_permutex2var_epi32(a, at, b);
        const __mmask16 from_c = _mm512_cmpge_epi32_mask(at, _mm512_set1_epi32(32));
        idx[k] = _mm512_mask_permutexvar_epi32(ab, from_c, _mm512_sub_epi32(at, _mm512_set1_epi32(32)), c);
    }
    // A block with an index out of range (never, after finalize_mesh) goes
    // to the scalar code whole.
    const __m512i n = _mm512_set1_epi32(int32_t(uint32_t(std::min<size_t>(run.vertex_count, UINT32_MAX))));
    if ((_mm512_cmplt_epu32_mask(idx[0], n) & _mm512_cmplt_epu32_mask(idx[1], n) &
         _mm512_cmplt_epu32_mask(idx[2], n)) != 0xFFFF)
        return 0xFFFFu << 16;
    // The corners' (fx, fy, zw, code), four vertices to a register (one per
    // 128-bit lane), then transposed: lane i of fx[k] is triangle first + i's
    // corner k. Loads and shuffles rather than gathers: with gathers, setup
    // took 10.8 ms against the scalar code's 7.8 (the 871k dragon at 1080p).
    static_assert(sizeof(ClipVertex) == 16 && offsetof(ClipVertex, fy) == 4 && offsetof(ClipVertex, code) == 12);
    const uint32_t* tri = run.indices + size_t(first) * 3;
    const __m128i* vertices = reinterpret_cast<const __m128i*>(run.vertices);
    __m512i fx[3], fy[3], code[3];
    for (int k = 0; k < 3; ++k) {
        __m512i q[4];  // q[r]: the corners of lanes r, r + 4, r + 8, r + 12
        for (int r = 0; r < 4; ++r) {
            const __m512i v = _mm512_castsi128_si512(_mm_loadu_si128(vertices + tri[3 * r + k]));
            const __m512i v1 = _mm512_inserti32x4(v, _mm_loadu_si128(vertices + tri[3 * (r + 4) + k]), 1);
            const __m512i v2 = _mm512_inserti32x4(v1, _mm_loadu_si128(vertices + tri[3 * (r + 8) + k]), 2);
            q[r] = _mm512_inserti32x4(v2, _mm_loadu_si128(vertices + tri[3 * (r + 12) + k]), 3);
        }
        // 4x4 transposes within each 128-bit lane.
        const __m512i t0 = _mm512_unpacklo_epi32(q[0], q[1]), t1 = _mm512_unpacklo_epi32(q[2], q[3]);
        const __m512i t2 = _mm512_unpackhi_epi32(q[0], q[1]), t3 = _mm512_unpackhi_epi32(q[2], q[3]);
        fx[k] = _mm512_unpacklo_epi64(t0, t1);
        fy[k] = _mm512_unpackhi_epi64(t0, t1);
        code[k] = _mm512_unpackhi_epi64(t2, t3);
    }
    const __m512i any = _mm512_or_si512(_mm512_or_si512(code[0], code[1]), code[2]);
    const __m512i all = _mm512_and_si512(_mm512_and_si512(code[0], code[1]), code[2]);
    const __mmask16 invalid = _mm512_test_epi32_mask(any, _mm512_set1_epi32(int32_t(kOutInvalid)));
    const __mmask16 rejected = _mm512_test_epi32_mask(all, _mm512_set1_epi32(int32_t(kRejectMask)));
    const __mmask16 clip = _mm512_test_epi32_mask(any, _mm512_set1_epi32(int32_t(kClipMask)));
    const __mmask16 is_outside = ~invalid & rejected;
    const __mmask16 unclipped = ~invalid & ~rejected & ~clip;  // add_triangle's cases

    // Twice the signed area in 64 bits, as add_triangle computes it, eight lanes at a time.
    const __m512i dx1 = _mm512_sub_epi32(fx[1], fx[0]), dy2 = _mm512_sub_epi32(fy[2], fy[0]);
    const __m512i dy1 = _mm512_sub_epi32(fy[1], fy[0]), dx2 = _mm512_sub_epi32(fx[2], fx[0]);
    const __m512i zero = _mm512_setzero_si512();
    const __m512i dx1_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dx1)),
                  dx1_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dx1, 1));
    const __m512i dy2_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dy2)),
                  dy2_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dy2, 1));
    const __m512i dy1_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dy1)),
                  dy1_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dy1, 1));
    const __m512i dx2_lo = _mm512_cvtepi32_epi64(_mm512_castsi512_si256(dx2)),
                  dx2_hi = _mm512_cvtepi32_epi64(_mm512_extracti64x4_epi64(dx2, 1));
    const __m512i area_lo = _mm512_sub_epi64(_mm512_mul_epi32(dx1_lo, dy2_lo), _mm512_mul_epi32(dy1_lo, dx2_lo));
    const __m512i area_hi = _mm512_sub_epi64(_mm512_mul_epi32(dx1_hi, dy2_hi), _mm512_mul_epi32(dy1_hi, dx2_hi));
    const __mmask16 zero_area =
        _mm512_kunpackb(_mm512_cmpeq_epi64_mask(area_hi, zero), _mm512_cmpeq_epi64_mask(area_lo, zero));
    const __mmask16 negative =
        _mm512_kunpackb(_mm512_cmplt_epi64_mask(area_hi, zero), _mm512_cmplt_epi64_mask(area_lo, zero));
    const __mmask16 front = run.mirrored ? __mmask16(~negative) : negative;
    const __mmask16 back_culled = run.instance_double_sided ? __mmask16(0) : __mmask16(unclipped & ~zero_area & ~front);

    // pixel_box, and its two tests.
    const __m512i min_x = _mm512_min_epi32(_mm512_min_epi32(fx[0], fx[1]), fx[2]);
    const __m512i max_x = _mm512_max_epi32(_mm512_max_epi32(fx[0], fx[1]), fx[2]);
    const __m512i min_y = _mm512_min_epi32(_mm512_min_epi32(fy[0], fy[1]), fy[2]);
    const __m512i max_y = _mm512_max_epi32(_mm512_max_epi32(fy[0], fy[1]), fy[2]);
    const __m512i up = _mm512_set1_epi32(int32_t(kSubpixel - 1 - kHalfSubpixel)),
                  down = _mm512_set1_epi32(int32_t(kHalfSubpixel));
    const __m512i x0 = _mm512_srai_epi32(_mm512_add_epi32(min_x, up), kSubpixelBits);
    const __m512i y0 = _mm512_srai_epi32(_mm512_add_epi32(min_y, up), kSubpixelBits);
    const __m512i x1 = _mm512_srai_epi32(_mm512_sub_epi32(max_x, down), kSubpixelBits);
    const __m512i y1 = _mm512_srai_epi32(_mm512_sub_epi32(max_y, down), kSubpixelBits);
    const __mmask16 empty = _mm512_cmpgt_epi32_mask(x0, x1) | _mm512_cmpgt_epi32_mask(y0, y1);
    const __mmask16 off_image = _mm512_cmplt_epi32_mask(x1, zero) | _mm512_cmplt_epi32_mask(y1, zero) |
                                _mm512_cmpge_epi32_mask(x0, _mm512_set1_epi32(run.width)) |
                                _mm512_cmpge_epi32_mask(y0, _mm512_set1_epi32(run.height));
    const __mmask16 kept = unclipped & ~zero_area & ~back_culled & ~empty & ~off_image;

    culled += size_t(_mm_popcnt_u32(back_culled));
    outside += size_t(_mm_popcnt_u32(is_outside));
    return uint32_t(kept) | uint32_t(__mmask16(~invalid & ~rejected & clip)) << 16;
}

// What the vertex pass needs of the view, for transform_8.
struct VertexTransform {
    DMat4 object_to_camera;
    double sx, sy, znear, zfar, guard, width, height;
    bool perspective;
};

// The vertex pass for 8 vertices (positions[0..8) to out[0..8)), with the
// operations of clip_position and Rasterizer::clip_vertex in their order, so
// the same bits: glm's mat4 * vec4 is (m[0] x + m[1] y) + (m[2] z + m[3] 1),
// and m[3] * 1 is m[3].
TOONKIT_AVX512 void transform_8(const VertexTransform& t, const Vec3* positions, ClipVertex* out) {
    static_assert(sizeof(Vec3) == 12 && sizeof(ClipVertex) == 16 && offsetof(ClipVertex, zw) == 8);
    const float* f = reinterpret_cast<const float*>(positions);
    const __m512 lo = _mm512_loadu_ps(f), hi = _mm512_castps256_ps512(_mm256_loadu_ps(f + 16));
    const __m512i every_third = _mm512_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21, 0, 0, 0, 0, 0, 0, 0, 0);
    auto coordinate = [&](int k) TOONKIT_AVX512 {
        const __m512 v = _mm512_permutex2var_ps(lo, _mm512_add_epi32(every_third, _mm512_set1_epi32(k)), hi);
        return _mm512_cvtps_pd(_mm512_castps512_ps256(v));
    };
    const __m512d x = coordinate(0), y = coordinate(1), z = coordinate(2);
    const DMat4& m = t.object_to_camera;
    auto row = [&](int r) TOONKIT_AVX512 {
        const __m512d a =
            _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(m[0][r]), x), _mm512_mul_pd(_mm512_set1_pd(m[1][r]), y));
        const __m512d b = _mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(m[2][r]), z), _mm512_set1_pd(m[3][r]));
        return _mm512_add_pd(a, b);
    };
    // CameraProjection::clip.
    const __m512d px = _mm512_mul_pd(_mm512_set1_pd(t.sx), row(0)), py = _mm512_mul_pd(_mm512_set1_pd(t.sy), row(1));
    const __m512d pz = _mm512_sub_pd(_mm512_setzero_pd(), row(2));  // -c.z: the sign flipped, exactly
    const __m512d pw = t.perspective ? pz : _mm512_set1_pd(1.0);

    const __m512d inf = _mm512_set1_pd(std::numeric_limits<double>::infinity());
    const __m512d ax = _mm512_abs_pd(px), ay = _mm512_abs_pd(py), az = _mm512_abs_pd(pz);
    const __mmask8 finite = _mm512_cmp_pd_mask(ax, inf, _CMP_LT_OQ) & _mm512_cmp_pd_mask(ay, inf, _CMP_LT_OQ) &
                            _mm512_cmp_pd_mask(az, inf, _CMP_LT_OQ);
    const __m512d neg_w = _mm512_sub_pd(_mm512_setzero_pd(), pw), guard_w = _mm512_mul_pd(_mm512_set1_pd(t.guard), pw);
    const __mmask8 out_far = t.zfar > 0 ? _mm512_cmp_pd_mask(pz, _mm512_set1_pd(t.zfar), _CMP_GT_OQ) : __mmask8(0);
    const std::pair<__mmask8, uint32_t> bits[] = {
        {__mmask8(~finite), kOutInvalid},
        {_mm512_cmp_pd_mask(pz, _mm512_set1_pd(t.znear), _CMP_NGE_UQ), kOutNear},
        {out_far, kOutFar},
        {_mm512_cmp_pd_mask(px, pw, _CMP_GT_OQ), kOutRight},
        {_mm512_cmp_pd_mask(px, neg_w, _CMP_LT_OQ), kOutLeft},
        {_mm512_cmp_pd_mask(py, pw, _CMP_GT_OQ), kOutTop},
        {_mm512_cmp_pd_mask(py, neg_w, _CMP_LT_OQ), kOutBottom},
        {__mmask8(_mm512_cmp_pd_mask(ax, guard_w, _CMP_GT_OQ) | _mm512_cmp_pd_mask(ay, guard_w, _CMP_GT_OQ)),
         kOutGuard},
    };
    __m256i code = _mm256_setzero_si256();
    for (const auto& [mask, bit] : bits)
        code = _mm256_mask_mov_epi32(code, mask, _mm256_or_si256(code, _mm256_set1_epi32(int32_t(bit))));
    const __mmask8 snapped = _mm256_testn_epi32_mask(code, _mm256_set1_epi32(int32_t(kClipMask | kOutInvalid)));

    // CameraProjection::pixel and snap.
    const __m512d half = _mm512_set1_pd(0.5), inv_w = _mm512_div_pd(_mm512_set1_pd(1.0), pw);
    const __m512d pixel_x =
        _mm512_mul_pd(_mm512_add_pd(half, _mm512_mul_pd(_mm512_mul_pd(half, px), inv_w)), _mm512_set1_pd(t.width));
    const __m512d pixel_y =
        _mm512_mul_pd(_mm512_sub_pd(half, _mm512_mul_pd(_mm512_mul_pd(half, py), inv_w)), _mm512_set1_pd(t.height));
    auto snap_8 = [&](__m512d pixel) TOONKIT_AVX512 {
        const __m512d s = _mm512_mul_pd(pixel, _mm512_set1_pd(double(kSubpixel)));
        const __mmask8 non_negative = _mm512_cmp_pd_mask(s, _mm512_setzero_pd(), _CMP_GE_OQ);
        const __m512d rounded = _mm512_mask_add_pd(_mm512_sub_pd(s, half), non_negative, s, half);
        return _mm256_maskz_mov_epi32(snapped, _mm512_cvttpd_epi32(rounded));
    };
    const __m256i fx = snap_8(pixel_x), fy = snap_8(pixel_y);
    const __m256i zw =
        _mm256_maskz_mov_epi32(snapped, _mm256_castps_si256(_mm512_cvtpd_ps(t.perspective ? inv_w : pz)));

    // To ClipVertex order: fx, fy, zw, code of vertex 0, then of vertex 1...
    const __m512i a = _mm512_inserti64x4(_mm512_castsi256_si512(fx), fy, 1);    // fx 0-7, fy 0-7
    const __m512i b = _mm512_inserti64x4(_mm512_castsi256_si512(zw), code, 1);  // zw 0-7, code 0-7
    const __m512i first = _mm512_setr_epi32(0, 8, 16, 24, 1, 9, 17, 25, 2, 10, 18, 26, 3, 11, 19, 27);
    __m512i* dst = reinterpret_cast<__m512i*>(out);
    _mm512_storeu_si512(dst, _mm512_permutex2var_epi32(a, first, b));
    _mm512_storeu_si512(dst + 1, _mm512_permutex2var_epi32(a, _mm512_add_epi32(first, _mm512_set1_epi32(4)), b));
}
TOONKIT_AVX512_WARNINGS_END
#endif

// The per-frame state shared by the passes.
class Rasterizer {
public:
    Rasterizer(const Scene& scene, const Camera& camera, const RasterOptions& options, Scratch& scratch)
        : m_scene(scene), m_options(options), m_camera(camera, options.width, options.height),
          m_vertices(scratch.vertices), m_chunks(scratch.chunks), m_corners(scratch.corners),
          m_ranges(scratch.ranges), m_range_start(scratch.range_start), m_tile_ends(scratch.tile_ends),
          m_tile_results(scratch.tile_results), m_busy_tiles(scratch.busy_tiles) {
        m_tiles_x = (options.width + kTileSize - 1) / kTileSize;
        m_tiles_y = (options.height + kTileSize - 1) / kTileSize;
        // The guard band keeps snapped coordinates below 2^27 subpixels, so
        // edge functions fit easily in 64 bits.
        m_guard = double(1 << 18) / double(std::max(options.width, options.height));
#if defined(TOONKIT_HAVE_AVX512)
        m_avx512 = options.allow_avx512 && has_avx512();
#endif
    }

    GBuffer run(RasterStats* stats);

private:
    void prepare_instances();
    // (clip x, clip y, view depth, clip w) of a mesh vertex. The transform
    // pass and the clipper must get the same bits from it (a clipped
    // triangle's unclipped corners must snap where its neighbours' do), so
    // libtoonkit is built with -ffp-contract=off: inlined copies cannot fuse
    // a multiply and an add differently (core/CMakeLists.txt). Out of line,
    // it cost the transform pass a third of its time.
    glm::dvec4 clip_position(const InstanceSetup& inst, size_t vertex) const {
        return m_camera.clip(DVec3(inst.object_to_camera * glm::dvec4(DVec3(inst.mesh->positions[vertex]), 1.0)));
    }
    // Outcodes and, where no plane needs clipping, the snapped position of a
    // clip-space vertex (transform_8 does the same for eight).
    ClipVertex clip_vertex(const glm::dvec4& p) const {
        ClipVertex v;
        uint32_t code = 0;
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) code |= kOutInvalid;
        if (!(p.z >= m_camera.znear())) code |= kOutNear;
        if (m_camera.zfar() > 0 && p.z > m_camera.zfar()) code |= kOutFar;
        if (p.x > p.w) code |= kOutRight;
        if (p.x < -p.w) code |= kOutLeft;
        if (p.y > p.w) code |= kOutTop;
        if (p.y < -p.w) code |= kOutBottom;
        if (std::abs(p.x) > m_guard * p.w || std::abs(p.y) > m_guard * p.w) code |= kOutGuard;
        v.code = code;
        v.fx = v.fy = 0;
        v.zw = 0;
        if ((code & (kClipMask | kOutInvalid)) == 0) {
            const double inv_w = 1.0 / p.w;  // perspective: w is the depth, so this is also 1/depth
            const glm::dvec2 pixel = m_camera.pixel(p, inv_w);
            v.fx = snap(pixel.x);
            v.fy = snap(pixel.y);
            v.zw = m_camera.perspective() ? float(inv_w) : float(p.z);
        }
        return v;
    }
    void transform_vertices();
    void setup_chunk(size_t chunk, ChunkResult& out);
    SetupRun setup_run(uint32_t instance_index) const;
    void setup_triangles(const SetupRun& run, uint32_t first, uint32_t last, ChunkResult& out);
    void clip_and_emit(const SetupRun& run, uint32_t triangle, ChunkResult& out, bool& culled);
    void emit_polygon(const SetupRun& run, uint32_t triangle, int count, const glm::dvec4* clip, const DVec3* bary,
                      ChunkResult& out, bool& culled);
    bool add_triangle(const SetupRun& run, uint32_t triangle, const ClipVertex* const v[3],
                      const std::array<Vec3, 3>* bary, ChunkResult& out);
    void sort_by_tile(const StagedTriangles& staged, ChunkResult& out);
    void bin();
    // No triangle reaches the tile (after bin()).
    bool tile_is_empty(size_t tile) const { return m_range_start[tile] == m_range_start[tile + 1]; }
    void fill_empty_tiles(int tile_row);
    void write_normal(const InstanceSetup& inst, const ScreenTriangle& t, const Vec3* interpolated, const Outputs& o,
                      size_t out) const;
    void finish_normals(const PendingNormals& pending, const TileVisibility& vis, const ScreenTriangle* const* triangles,
                        const Outputs& o, int rows) const;
#if defined(TOONKIT_HAVE_AVX512)
    TOONKIT_AVX512 void finish_normals_avx512(const PendingNormals& pending, const TileVisibility& vis,
                                              const ScreenTriangle* const* triangles, const Outputs& o, int rows) const;
#endif
    template <bool kPerspective>
    void rasterize_tile(int tile, TileResult& result);
    uint32_t material_of(const InstanceSetup& inst, uint32_t triangle) const {
        const Mesh& mesh = *inst.mesh;
        return mesh.triangle_materials.empty() ? inst.instance->material : mesh.triangle_materials[triangle];
    }

    const Scene& m_scene;
    const RasterOptions& m_options;
    CameraProjection m_camera;
    int m_tiles_x = 0, m_tiles_y = 0;
    double m_guard = 1;
    std::vector<InstanceSetup> m_instances;
    size_t m_triangle_count = 0;
    std::vector<ClipVertex, UninitializedPixelAllocator<ClipVertex>>& m_vertices;
    std::vector<ChunkResult>& m_chunks;
    CornerTable& m_corners;
    std::vector<TileRange>& m_ranges;
    std::vector<size_t>& m_range_start;  // tiles + 1 offsets into m_ranges
    std::vector<uint32_t, PixelAllocator<uint32_t>>& m_tile_ends;
    std::vector<TileResult>& m_tile_results;
    std::vector<int>& m_busy_tiles;
    Outputs m_out;
    bool m_avx512 = false;  // the passes with an AVX-512 version use it
};

void Rasterizer::prepare_instances() {
    const std::string& src = m_scene.source;
    size_t vertices = 0;
    for (size_t i = 0; i < m_scene.instances.size(); ++i) {
        const Instance& instance = m_scene.instances[i];
        const std::string place = "instance '" + instance.name + "'";
        if (instance.mesh >= m_scene.meshes.size())
            throw Error(located(src, place, "mesh index " + std::to_string(instance.mesh) + " out of range (" +
                                                std::to_string(m_scene.meshes.size()) + " meshes)"));
        const Mesh& mesh = m_scene.meshes[instance.mesh];
        auto check_material = [&](uint32_t m) {
            if (m >= m_scene.materials.size())
                throw Error(located(src, place, "material index " + std::to_string(m) + " out of range (" +
                                                    std::to_string(m_scene.materials.size()) + " materials)"));
            const int texture = m_scene.materials[m].base_color_texture;
            if (texture >= int(m_scene.textures.size()))
                throw Error(located(src, "material '" + m_scene.materials[m].name + "'",
                                    "texture index " + std::to_string(texture) + " out of range"));
        };
        if (mesh.triangle_materials.empty()) {
            check_material(instance.material);
        } else {
            if (mesh.triangle_materials.size() != mesh.triangle_count())
                throw Error(located(src, "mesh '" + mesh.name + "'", "triangle_materials has " +
                                                                         std::to_string(mesh.triangle_materials.size()) +
                                                                         " entries for " +
                                                                         std::to_string(mesh.triangle_count()) +
                                                                         " triangles"));
            for (uint32_t m : mesh.triangle_materials) check_material(m);
        }
        InstanceSetup setup;
        setup.instance = &instance;
        setup.mesh = &mesh;
        setup.first_triangle = m_triangle_count;
        setup.first_vertex = vertices;
        setup.object_to_camera = m_camera.world_to_camera() * DMat4(instance.object_to_world);
        const glm::mat3 linear(instance.object_to_world);
        setup.mirrored = glm::determinant(linear) < 0.0f;
        setup.normal_to_world = glm::transpose(glm::inverse(linear));
        setup.normals = mesh.normals.size() == mesh.positions.size() ? mesh.normals.data() : nullptr;
        m_instances.push_back(setup);
        m_triangle_count += mesh.triangle_count();
        vertices += mesh.positions.size();
    }
    m_vertices.resize(vertices);
}

void Rasterizer::transform_vertices() {
    for (const InstanceSetup& inst : m_instances) {
        const size_t count = inst.mesh->positions.size();
        ClipVertex* out = m_vertices.data() + inst.first_vertex;
#if defined(TOONKIT_HAVE_AVX512)
        const VertexTransform vt{inst.object_to_camera, m_camera.scale_x(), m_camera.scale_y(), m_camera.znear(),
                                 m_camera.zfar(),       m_guard,            m_camera.width(),   m_camera.height(),
                                 m_camera.perspective()};
#endif
        const Vec3* positions = inst.mesh->positions.data();
        tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
            size_t i = r.begin();
#if defined(TOONKIT_HAVE_AVX512)
            if (m_avx512)
                for (; r.end() - i >= 8; i += 8) transform_8(vt, positions + i, out + i);
#endif
            for (; i != r.end(); ++i) out[i] = clip_vertex(clip_position(inst, i));
        });
    }
}

// Keeps a snapped triangle that covers some pixel centre: decides facing,
// culls, orients it counter-clockwise. `v` are its corners (only fx, fy and
// zw are read), `bary` their barycentrics in the mesh triangle when it was
// clipped. Returns false when it was culled.
// The tests that can drop the triangle come first and read the corners alone:
// about half of a closed mesh's triangles are back faces and, on a dense one,
// many of the rest fall between pixel centres; neither should cost more than
// these few integer operations. Inlined into setup_triangles' loop, which
// calls it for nearly every triangle.
[[gnu::always_inline]] inline bool Rasterizer::add_triangle(const SetupRun& run, uint32_t triangle,
                                                            const ClipVertex* const v[3],
                                                            const std::array<Vec3, 3>* bary, ChunkResult& out) {
    const int64_t area = int64_t(v[1]->fx - v[0]->fx) * (v[2]->fy - v[0]->fy) -
                         int64_t(v[1]->fy - v[0]->fy) * (v[2]->fx - v[0]->fx);
    if (area == 0) return true;
    // glTF front faces are counter-clockwise in NDC (y up), which is a
    // negative area in pixel space (y down); a mirroring transform reverses it.
    const bool front = (area < 0) != run.mirrored;
    if (!front && !run.double_sided(triangle)) return false;
    const PixelBox box = pixel_box(v);
    if (box.x0 > box.x1 || box.y0 > box.y1) return true;  // between pixel centres
    if (box.x1 < 0 || box.y1 < 0 || box.x0 >= run.width || box.y0 >= run.height) return true;
    const int bx0 = std::max(box.x0, 0), by0 = std::max(box.y0, 0);
    const int bx1 = std::min(box.x1, run.width - 1), by1 = std::min(box.y1, run.height - 1);

    // Counter-clockwise: a negative area swaps corners 1 and 2.
    const int order[3] = {0, area < 0 ? 2 : 1, area < 0 ? 1 : 2};
    ScreenTriangle& t = out.triangles->emplace_back();
    for (int k = 0; k < 3; ++k) {
        t.x[k] = v[order[k]]->fx;
        t.y[k] = v[order[k]]->fy;
        t.zw[k] = v[order[k]]->zw;
    }
    t.instance = run.instance_index;
    t.triangle = triangle;
    std::copy_n(run.indices + size_t(triangle) * 3, 3, t.vertex);
    t.swapped = area < 0 ? 1 : 0;
    t.flip = front ? 0 : 1;
    t.small = box.x1 - box.x0 < kSmallSpan && box.y1 - box.y0 < kSmallSpan;
    t.box[0] = uint16_t(bx0);
    t.box[1] = uint16_t(by0);
    t.box[2] = uint16_t(bx1);
    t.box[3] = uint16_t(by1);
    t.corners = -1;
    if (bary) {
        const std::array<Vec3, 3> corners = {(*bary)[order[0]], (*bary)[order[1]], (*bary)[order[2]]};
        t.corners = int32_t(m_corners.push_back(corners) - m_corners.begin());
    }
    uint32_t* const tile_counts = out.tile_ends;
    for_each_tile(t, run.tiles_x, [&](size_t tile) { ++tile_counts[tile]; });
    return true;
}

SetupRun Rasterizer::setup_run(uint32_t instance_index) const {
    const InstanceSetup& inst = m_instances[instance_index];
    const Mesh& mesh = *inst.mesh;
    SetupRun run;
    run.inst = &inst;
    run.instance_index = instance_index;
    run.indices = mesh.indices.data();
    run.vertices = m_vertices.data() + inst.first_vertex;
    run.vertex_count = mesh.positions.size();
    run.materials = m_scene.materials.data();
    if (mesh.triangle_materials.empty())
        run.instance_double_sided = m_scene.materials[inst.instance->material].double_sided;
    else
        run.triangle_materials = mesh.triangle_materials.data();
    run.mirrored = inst.mirrored;
    run.width = m_options.width;
    run.height = m_options.height;
    run.tiles_x = m_tiles_x;
    return run;
}

// Triangles [first, last) of one instance.
void Rasterizer::setup_triangles(const SetupRun& run, uint32_t first, uint32_t last, ChunkResult& out) {
    const uint32_t* const indices = run.indices;
    const ClipVertex* const vertices = run.vertices;
    const size_t n = run.vertex_count;
    size_t culled = 0, clipped = 0, outside = 0;
    auto set_up = [&](uint32_t triangle) __attribute__((always_inline)) {
        const uint32_t* idx = indices + size_t(triangle) * 3;
        // finalize_mesh drops these; a mesh that skipped it must still not crash.
        if (idx[0] >= n || idx[1] >= n || idx[2] >= n) return;
        const ClipVertex* v[3] = {&vertices[idx[0]], &vertices[idx[1]], &vertices[idx[2]]};
        const uint32_t any = v[0]->code | v[1]->code | v[2]->code;
        if (any & kOutInvalid) return;
        if (v[0]->code & v[1]->code & v[2]->code & kRejectMask) {
            ++outside;
            return;
        }
        bool is_culled = false;
        if ((any & kClipMask) == 0) {
            is_culled = !add_triangle(run, triangle, v, nullptr, out);
        } else {
            if (any & kOutNear) ++clipped;
            clip_and_emit(run, triangle, out, is_culled);
        }
        if (is_culled) ++culled;
    };
#if defined(__SSE2__)
    // A scanned mesh's triangles reach far apart in its vertex array (the
    // 871k dragon: half of them more than a thousand vertices from the one
    // before), so the corners are asked for a few triangles ahead.
    // Prefetches of stray indices are harmless.
    auto prefetch = [&](uint32_t triangle) {
        const uint32_t* ahead = indices + size_t(triangle) * 3;
        for (int c = 0; c < 3; ++c)
            if (ahead[c] < n) _mm_prefetch(reinterpret_cast<const char*>(vertices + ahead[c]), _MM_HINT_T0);
    };
#endif
    uint32_t triangle = first;
#if defined(TOONKIT_HAVE_AVX512)
    // Sixteen at a time where filter_16 applies (a run without triangle materials).
    if (m_avx512 && !run.triangle_materials) {
        for (; last - triangle >= 16; triangle += 16) {
            if (last - triangle >= 16 + kSetupPrefetch)
                for (uint32_t k = 0; k < 16; ++k) prefetch(triangle + kSetupPrefetch + k);
            const uint32_t lanes = filter_16(run, triangle, culled, outside);
            const uint32_t kept = lanes & 0xFFFF;
            for (uint32_t rest = kept | lanes >> 16; rest != 0; rest &= rest - 1) {
                const uint32_t lane = uint32_t(__builtin_ctz(rest)), t = triangle + lane;
                if (kept >> lane & 1) {
                    // Past the tests before add_triangle's, which it passes again.
                    const uint32_t* idx = indices + size_t(t) * 3;
                    const ClipVertex* v[3] = {&vertices[idx[0]], &vertices[idx[1]], &vertices[idx[2]]};
                    if (!add_triangle(run, t, v, nullptr, out)) ++culled;
                } else {
                    set_up(t);
                }
            }
        }
    }
#endif
    for (; triangle != last; ++triangle) {
#if defined(__SSE2__)
        if (last - triangle > kSetupPrefetch) prefetch(triangle + kSetupPrefetch);
#endif
        set_up(triangle);
    }
    out.culled += culled;
    out.clipped += clipped;
    out.outside += outside;
}

// Sutherland-Hodgman against near, far and the guard band in clip space
// (every plane is linear in the homogeneous vertex, so clipping there is
// exact). Intersections are always computed from the inside end of an edge,
// so two triangles sharing the edge get bit-identical new vertices.
void Rasterizer::clip_and_emit(const SetupRun& run, uint32_t triangle, ChunkResult& out, bool& culled) {
    constexpr int kMax = 12;
    glm::dvec4 clip[2][kMax];
    DVec3 bary[2][kMax];
    int count = 3;
    const uint32_t* idx = run.indices + size_t(triangle) * 3;
    for (int k = 0; k < 3; ++k) {
        clip[0][k] = clip_position(*run.inst, idx[k]);
        bary[0][k] = DVec3(k == 0, k == 1, k == 2);
    }
    const double g = m_guard, n = m_camera.znear(), f = m_camera.zfar();
    auto plane = [&](int which, const glm::dvec4& p) {
        switch (which) {
            case 0: return p.z - n;
            case 1: return f - p.z;
            case 2: return g * p.w - p.x;
            case 3: return g * p.w + p.x;
            case 4: return g * p.w - p.y;
            default: return g * p.w + p.y;
        }
    };
    int src = 0;
    for (int which = 0; which < 6 && count > 0; ++which) {
        if (which == 1 && !(f > 0)) continue;
        const int dst = 1 - src;
        int written = 0;
        for (int i = 0; i < count; ++i) {
            const int j = (i + 1) % count;
            const double di = plane(which, clip[src][i]), dj = plane(which, clip[src][j]);
            const bool in_i = di >= 0, in_j = dj >= 0;
            if (in_i) {
                clip[dst][written] = clip[src][i];
                bary[dst][written++] = bary[src][i];
            }
            if (in_i != in_j) {
                const int a = in_i ? i : j, b = in_i ? j : i;  // a inside
                const double da = in_i ? di : dj, db = in_i ? dj : di;
                const double t = da / (da - db);
                clip[dst][written] = clip[src][a] + t * (clip[src][b] - clip[src][a]);
                bary[dst][written++] = bary[src][a] + t * (bary[src][b] - bary[src][a]);
            }
        }
        count = written;
        src = dst;
    }
    if (count >= 3) emit_polygon(run, triangle, count, clip[src], bary[src], out, culled);
}

void Rasterizer::emit_polygon(const SetupRun& run, uint32_t triangle, int count, const glm::dvec4* clip,
                              const DVec3* bary, ChunkResult& out, bool& culled) {
    ClipVertex snapped[12];
    for (int k = 0; k < count; ++k) {
        const glm::dvec4& p = clip[k];
        const glm::dvec2 pixel = m_camera.pixel(p);
        snapped[k].fx = snap(pixel.x);
        snapped[k].fy = snap(pixel.y);
        snapped[k].zw = m_camera.perspective() ? float(1.0 / p.z) : float(p.z);
        snapped[k].code = 0;
    }
    for (int k = 1; k + 1 < count; ++k) {
        const ClipVertex* const fan[3] = {&snapped[0], &snapped[k], &snapped[k + 1]};
        const std::array<Vec3, 3> corners = {Vec3(bary[0]), Vec3(bary[k]), Vec3(bary[k + 1])};
        if (!add_triangle(run, triangle, fan, &corners, out)) culled = true;
    }
}

void Rasterizer::setup_chunk(size_t chunk, ChunkResult& out) {
    // No nesting: setup_chunk waits on nothing, so a thread runs one at a time.
    static thread_local StagedTriangles staging;
    staging.clear();
    out.triangles = &staging;
    const size_t begin = chunk * kChunkTriangles, end = std::min(begin + kChunkTriangles, m_triangle_count);
    // No reserve for every triangle: the staging and the bins are kept
    // between frames and grow to what survives culling (about a third of a
    // closed mesh).
    // The instance holding `begin`: the last one starting at or before it.
    size_t i = size_t(std::upper_bound(m_instances.begin(), m_instances.end(), begin,
                                       [](size_t g, const InstanceSetup& s) { return g < s.first_triangle; }) -
                      m_instances.begin()) - 1;
    // One run per instance the chunk reaches (an instance without triangles
    // gives an empty one).
    for (size_t g = begin; g < end; ++i) {
        const InstanceSetup& inst = m_instances[i];
        const size_t run_end = std::min(end, inst.first_triangle + inst.mesh->triangle_count());
        setup_triangles(setup_run(uint32_t(i)), uint32_t(g - inst.first_triangle),
                        uint32_t(run_end - inst.first_triangle), out);
        g = run_end;
    }
    out.triangles = nullptr;
    sort_by_tile(staging, out);
}

// Copies a triangle with streaming stores: the bins are read by the tile pass
// only once setup is done with every chunk, from memory, so reading their
// lines in before overwriting them (as ordinary stores do) is wasted traffic.
// Successive triangles of a chunk mostly go to the same tile, one after the
// other, so the write-combining buffers fill whole lines.
inline void stream_copy(ScreenTriangle* dst, const ScreenTriangle& src) {
#if defined(__SSE2__) && defined(__x86_64__)  // _mm_stream_si64 is x86-64 only
    static_assert(sizeof(ScreenTriangle) % 8 == 0, "copied in 8-byte words");
    long long words[sizeof(ScreenTriangle) / 8];
    std::memcpy(words, &src, sizeof(words));
    long long* const out = reinterpret_cast<long long*>(dst);
    for (size_t k = 0; k < sizeof(words) / 8; ++k) _mm_stream_si64(out + k, words[k]);
#else
    *dst = src;
#endif
}

// Copies a chunk's staged triangles into its bins, sorted by tile: the counts
// become where each tile's triangles end.
void Rasterizer::sort_by_tile(const StagedTriangles& staged, ChunkResult& out) {
    const size_t tiles = size_t(m_tiles_x) * size_t(m_tiles_y);
    uint32_t* const ends = out.tile_ends;
    size_t running = 0;
    for (size_t tile = 0; tile < tiles; ++tile) {
        const uint32_t n = ends[tile];
        ends[tile] = uint32_t(running);  // the tile's start, its end once the copy is done
        running += n;
    }
    if (running > UINT32_MAX)
        throw Error(located(m_scene.source, "raster", "more than 2^32 triangle-tile pairs in a chunk of triangles"));
    out.bins.resize(running);
    ScreenTriangle* const bins = out.bins.data();
    for (const ScreenTriangle& t : staged)
        for_each_tile(t, m_tiles_x, [&](size_t tile) { stream_copy(bins + ends[tile]++, t); });
    end_streaming();
}

// Every tile's ranges of triangles, one per chunk with triangles there, in
// chunk order: so, in submission order.
void Rasterizer::bin() {
    const size_t tiles = size_t(m_tiles_x) * m_tiles_y, chunks = m_chunks.size();
    m_ranges.clear();
    m_range_start.assign(tiles + 1, 0);
    for (size_t tile = 0; tile < tiles; ++tile) {
        m_range_start[tile] = m_ranges.size();
        for (size_t c = 0; c < chunks; ++c) {
            const uint32_t* ends = m_chunks[c].tile_ends;
            const uint32_t begin = tile == 0 ? 0 : ends[tile - 1], end = ends[tile];
            if (end > begin) m_ranges.push_back({m_chunks[c].bins.data() + begin, end - begin});
        }
    }
    m_range_start[tiles] = m_ranges.size();
}

// Depth and barycentrics at a covered pixel centre from its edge functions
// l_i (bias added back); kept in one place so that cover and cover_small
// (which does the same operations, in the same order, two pixels a lane
// pair) give the same bits.
template <bool kPerspective>
struct PixelInterpolation {
    double area, inv_area, zw0, zw1, zw2;

    explicit PixelInterpolation(const ScreenTriangle& t)
        : area(double(int64_t(t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - int64_t(t.y[1] - t.y[0]) * (t.x[2] - t.x[0]))),
          inv_area(1.0 / area), zw0(t.zw[0]), zw1(t.zw[1]), zw2(t.zw[2]) {}

    void at(double l0, double l1, double l2, double& z, double& b1, double& b2) const {
        if constexpr (kPerspective) {
            // 1/Z is affine in screen space; the corner weights l_i / w_i
            // give the perspective-correct barycentrics.
            const double q0 = l0 * zw0, q1 = l1 * zw1, q2 = l2 * zw2;
            const double s = 1.0 / (q0 + q1 + q2);
            z = area * s;
            b1 = q1 * s;
            b2 = q2 * s;
        } else {
            z = (l0 * zw0 + l1 * zw1 + l2 * zw2) * inv_area;
            b1 = l1 * inv_area;
            b2 = l2 * inv_area;
        }
    }
#if defined(__SSE2__)
    void at(__m128d l0, __m128d l1, __m128d l2, __m128d& z, __m128d& b1, __m128d& b2) const {
        const __m128d w0 = _mm_set1_pd(zw0), w1 = _mm_set1_pd(zw1), w2 = _mm_set1_pd(zw2);
        if constexpr (kPerspective) {
            const __m128d q0 = _mm_mul_pd(l0, w0), q1 = _mm_mul_pd(l1, w1), q2 = _mm_mul_pd(l2, w2);
            const __m128d s = _mm_div_pd(_mm_set1_pd(1.0), _mm_add_pd(_mm_add_pd(q0, q1), q2));
            z = _mm_mul_pd(_mm_set1_pd(area), s);
            b1 = _mm_mul_pd(q1, s);
            b2 = _mm_mul_pd(q2, s);
        } else {
            const __m128d ia = _mm_set1_pd(inv_area);
            z = _mm_mul_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(l0, w0), _mm_mul_pd(l1, w1)), _mm_mul_pd(l2, w2)), ia);
            b1 = _mm_mul_pd(l1, ia);
            b2 = _mm_mul_pd(l2, ia);
        }
    }
#endif
};

// Coverage and depth of triangle `t` (`index` in the tile's list) over the
// pixels [bx0, bx1] x [by0, by1] of the tile whose first pixel is (x0, y0), a
// pixel at a time in 64-bit edge functions: any triangle the guard band admits.
template <bool kPerspective>
void cover(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1, int x0, int y0,
           TileVisibility& vis) {
    const EdgeFunctions edges(t.x, t.y, bx0, by0);
    const int64_t* const bias = edges.bias;
    int64_t row[3] = {edges.value[0], edges.value[1], edges.value[2]};
    const PixelInterpolation<kPerspective> interpolate(t);
    for (int y = by0; y <= by1; ++y) {
        int64_t e0 = row[0], e1 = row[1], e2 = row[2];
        const int base = (y - y0) * kTileSize - x0;
        for (int x = bx0; x <= bx1; ++x) {
            if ((e0 | e1 | e2) >= 0) {
                double z, b1, b2;
                interpolate.at(double(e0 + bias[0]), double(e1 + bias[1]), double(e2 + bias[2]), z, b1, b2);
                const float zf = float(z);
                const int p = base + x;
                if (zf < vis.depth[p]) {  // strict: the first triangle submitted wins a tie
                    vis.depth[p] = zf;
                    vis.visible[p] = index;
                    vis.u1[p] = float(b1);
                    vis.u2[p] = float(b2);
                }
            }
            e0 += edges.step_x[0];
            e1 += edges.step_x[1];
            e2 += edges.step_x[2];
        }
        row[0] += edges.step_y[0];
        row[1] += edges.step_y[1];
        row[2] += edges.step_y[2];
    }
}

#if defined(__SSE2__)
// cover_small's walk: a small triangle's edge functions in the four lanes of
// a quad of two by two pixels, (x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1),
// starting at the quad whose first pixel is (bx0, by0), with their steps to
// the next quad right and down, and which lanes lie in the box; and a quad's
// values in the tile's buffers, two of a row and two of the row below.
struct QuadWalk {
    __m128i row[3], step2_x[3], step2_y[3], bias[3];
    const __m128i lane_x = _mm_setr_epi32(0, 1, 0, 1), lane_y = _mm_setr_epi32(0, 0, 1, 1);

    [[gnu::always_inline]] QuadWalk(const ScreenTriangle& t, int bx0, int by0) {
        const EdgeFunctions edges(t.x, t.y, bx0, by0);
        for (int e = 0; e < 3; ++e) {
            const int32_t sx = int32_t(edges.step_x[e]), sy = int32_t(edges.step_y[e]);
            row[e] = _mm_add_epi32(_mm_set1_epi32(int32_t(edges.value[e])), _mm_setr_epi32(0, sx, sy, sx + sy));
            step2_x[e] = _mm_set1_epi32(2 * sx);
            step2_y[e] = _mm_set1_epi32(2 * sy);
            bias[e] = _mm_set1_epi32(int32_t(edges.bias[e]));
        }
    }
    // Lanes below by1 are outside the box: 0 > by1 - y - lane_y for them.
    [[gnu::always_inline]] __m128i rows_in_box(int y, int by1) const {
        return _mm_cmpgt_epi32(_mm_set1_epi32(by1 - y + 1), lane_y);
    }
    // The lanes of the quad at x whose centre is covered (all bits set).
    [[gnu::always_inline]] __m128i inside(const __m128i e[3], __m128i rows_in_box, int x, int bx1) const {
        const __m128i in_box = _mm_and_si128(rows_in_box, _mm_cmpgt_epi32(_mm_set1_epi32(bx1 - x + 1), lane_x));
        return _mm_andnot_si128(_mm_srai_epi32(_mm_or_si128(_mm_or_si128(e[0], e[1]), e[2]), 31), in_box);
    }
    [[gnu::always_inline]] static __m128 load(const float* at) {
        return _mm_castpd_ps(_mm_loadh_pd(_mm_load_sd(reinterpret_cast<const double*>(at)),
                                          reinterpret_cast<const double*>(at + kTileSize)));
    }
    [[gnu::always_inline]] static void store(float* at, __m128 v) {
        _mm_storel_pd(reinterpret_cast<double*>(at), _mm_castps_pd(v));
        _mm_storeh_pd(reinterpret_cast<double*>(at + kTileSize), _mm_castps_pd(v));
    }
};

// cover for a small triangle (ScreenTriangle::small), in quads of two by two
// pixels, the four lanes of an SSE register, and without a branch inside a
// quad: a dense mesh's triangles cover a pixel or two of a box of at most two
// by two (two thirds of the 871k dragon's at 1080p), and whether a given
// centre is inside is a coin toss the branch predictor loses. The edge
// functions fit in 32-bit lanes (see kSmallSpan); depth and barycentrics are
// computed in double as cover does, so both give the same bits.
template <bool kPerspective>
[[gnu::always_inline]] inline void cover_small(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1,
                                               int by1, int x0, int y0, TileVisibility& vis) {
    const PixelInterpolation<kPerspective> interpolate(t);
    QuadWalk walk(t, bx0, by0);
    const __m128i index4 = _mm_set1_epi32(int32_t(index));
    for (int y = by0; y <= by1; y += 2) {
        __m128i e[3] = {walk.row[0], walk.row[1], walk.row[2]};
        const int base = (y - y0) * kTileSize - x0;
        const __m128i rows_in_box = walk.rows_in_box(y, by1);
        for (int x = bx0; x <= bx1; x += 2) {
            const __m128i inside = walk.inside(e, rows_in_box, x, bx1);
            const __m128i l0 = _mm_add_epi32(e[0], walk.bias[0]), l1 = _mm_add_epi32(e[1], walk.bias[1]),
                          l2 = _mm_add_epi32(e[2], walk.bias[2]);
            auto high = [](__m128i v) { return _mm_cvtepi32_pd(_mm_shuffle_epi32(v, 0xEE)); };
            __m128d z_lo, b1_lo, b2_lo, z_hi, b1_hi, b2_hi;
            interpolate.at(_mm_cvtepi32_pd(l0), _mm_cvtepi32_pd(l1), _mm_cvtepi32_pd(l2), z_lo, b1_lo, b2_lo);
            interpolate.at(high(l0), high(l1), high(l2), z_hi, b1_hi, b2_hi);
            auto to_float = [](__m128d lo, __m128d hi) { return _mm_movelh_ps(_mm_cvtpd_ps(lo), _mm_cvtpd_ps(hi)); };
            const __m128 zf = to_float(z_lo, z_hi);
            const int p = base + x;
            const __m128 depth = QuadWalk::load(vis.depth + p);
            // Strict: the first triangle submitted wins a tie. The lanes
            // that do not take this triangle are written back as read.
            const __m128 nearer = _mm_and_ps(_mm_cmplt_ps(zf, depth), _mm_castsi128_ps(inside));
            auto select = [&](__m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(nearer, a), _mm_andnot_ps(nearer, b)); };
            QuadWalk::store(vis.depth + p, select(zf, depth));
            QuadWalk::store(vis.u1 + p, select(to_float(b1_lo, b1_hi), QuadWalk::load(vis.u1 + p)));
            QuadWalk::store(vis.u2 + p, select(to_float(b2_lo, b2_hi), QuadWalk::load(vis.u2 + p)));
            float* const visible = reinterpret_cast<float*>(vis.visible + p);
            QuadWalk::store(visible, select(_mm_castsi128_ps(index4), QuadWalk::load(visible)));
            for (int k = 0; k < 3; ++k) e[k] = _mm_add_epi32(e[k], walk.step2_x[k]);
        }
        for (int k = 0; k < 3; ++k) walk.row[k] = _mm_add_epi32(walk.row[k], walk.step2_y[k]);
    }
}
#endif

#if defined(TOONKIT_HAVE_AVX512)
TOONKIT_AVX512_WARNINGS_BEGIN
// cover_small in blocks of four by four pixels, the sixteen lanes of an
// AVX-512 register (lane 4 r + c: pixel (x + c, y + r) of the block at x, y),
// without a branch inside a block: lanes outside the box or the triangle are
// masked, and the masked loads and stores do not touch them. Most triangles
// of a dense mesh have a box of at most four by four, one block; walked in
// quads of two by two (cover_small), those took 0.4 ms more of the 871k
// dragon's 1080p frame, and SSE's quads 1.7 ms more. PixelInterpolation's
// operations in its order, so the same bits as cover and cover_small.
template <bool kPerspective>
TOONKIT_AVX512 void cover_small_avx512(const ScreenTriangle& t, uint32_t index, int bx0, int by0, int bx1, int by1,
                                       int x0, int y0, TileVisibility& vis) {
    const PixelInterpolation<kPerspective> interpolate(t);
    // EdgeFunctions' values, steps and biases, the three edges in lanes 0-2
    // of one register (lane 3 is unused): in 32 bits, as they fit (kSmallSpan),
    // they are the same numbers.
    const __m128i xs = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.x));  // x0 x1 x2 (y0)
    const __m128i ys = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.y));  // y0 y1 y2 (zw0)
    // Edge e runs from corner a = e + 1 to corner c = e + 2 (mod 3).
    const __m128i xa = _mm_shuffle_epi32(xs, _MM_SHUFFLE(3, 0, 2, 1));
    const __m128i ya = _mm_shuffle_epi32(ys, _MM_SHUFFLE(3, 0, 2, 1));
    const __m128i xc = _mm_shuffle_epi32(xs, _MM_SHUFFLE(3, 1, 0, 2));
    const __m128i yc = _mm_shuffle_epi32(ys, _MM_SHUFFLE(3, 1, 0, 2));
    const __m128i dx = _mm_sub_epi32(xc, xa), dy = _mm_sub_epi32(yc, ya);
    const __m128i zero4 = _mm_setzero_si128();
    const __m128i top_left =
        _mm_or_si128(_mm_cmplt_epi32(dy, zero4), _mm_and_si128(_mm_cmpeq_epi32(dy, zero4), _mm_cmpgt_epi32(dx, zero4)));
    const __m128i bias3 = _mm_andnot_si128(top_left, _mm_set1_epi32(1));
    const __m128i cx = _mm_set1_epi32(int32_t(bx0 * kSubpixel + kHalfSubpixel));
    const __m128i cy = _mm_set1_epi32(int32_t(by0 * kSubpixel + kHalfSubpixel));
    const __m128i value3 = _mm_sub_epi32(
        _mm_sub_epi32(_mm_mullo_epi32(dx, _mm_sub_epi32(cy, ya)), _mm_mullo_epi32(dy, _mm_sub_epi32(cx, xa))), bias3);
    const __m128i step_x3 = _mm_slli_epi32(_mm_sub_epi32(zero4, dy), kSubpixelBits);
    const __m128i step_y3 = _mm_slli_epi32(dx, kSubpixelBits);
    const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512i column = _mm512_and_si512(lane, _mm512_set1_epi32(3)), row = _mm512_srli_epi32(lane, 2);
    __m512i block_row[3], step4_x[3], step4_y[3], bias[3];
    for (int e = 0; e < 3; ++e) {
        auto broadcast = [e](__m128i v) TOONKIT_AVX512 {
            return _mm512_permutexvar_epi32(_mm512_set1_epi32(e), _mm512_castsi128_si512(v));
        };
        const __m512i sx = broadcast(step_x3), sy = broadcast(step_y3);
        block_row[e] = _mm512_add_epi32(broadcast(value3),
                                        _mm512_add_epi32(_mm512_mullo_epi32(column, sx), _mm512_mullo_epi32(row, sy)));
        step4_x[e] = _mm512_slli_epi32(sx, 2);
        step4_y[e] = _mm512_slli_epi32(sy, 2);
        bias[e] = broadcast(bias3);
    }
    const __m512d w0 = _mm512_set1_pd(interpolate.zw0), w1 = _mm512_set1_pd(interpolate.zw1),
                  w2 = _mm512_set1_pd(interpolate.zw2);
    const __m512d area = _mm512_set1_pd(interpolate.area), inv_area = _mm512_set1_pd(interpolate.inv_area);
    const __m128 index4 = _mm_castsi128_ps(_mm_set1_epi32(int32_t(index)));
    // The block at (x, y), `rows` rows of the box from y, its edge functions e.
    auto block = [&](int x, int y, const __m512i* e, int rows) TOONKIT_AVX512 __attribute__((always_inline)) {
        const __mmask16 in_box = _mm512_cmplt_epi32_mask(row, _mm512_set1_epi32(rows)) &
                                 _mm512_cmple_epi32_mask(column, _mm512_set1_epi32(bx1 - x));
        const __mmask16 inside =
            in_box & _mm512_cmpge_epi32_mask(_mm512_or_si512(_mm512_or_si512(e[0], e[1]), e[2]), _mm512_setzero_si512());
        // Lanes 8-15 are rows 2 and 3: a block of one or two rows needs half the divisions.
        const int halves = rows <= 2 ? 1 : 2;
        __m256 zf[2], b1f[2], b2f[2];
        for (int half = 0; half < halves; ++half) {
            auto to_double = [&](__m512i v) TOONKIT_AVX512 {
                return _mm512_cvtepi32_pd(half == 0 ? _mm512_castsi512_si256(v) : _mm512_extracti64x4_epi64(v, 1));
            };
            const __m512d l0 = to_double(_mm512_add_epi32(e[0], bias[0]));
            const __m512d l1 = to_double(_mm512_add_epi32(e[1], bias[1]));
            const __m512d l2 = to_double(_mm512_add_epi32(e[2], bias[2]));
            __m512d z, b1, b2;
            if constexpr (kPerspective) {
                const __m512d q0 = _mm512_mul_pd(l0, w0), q1 = _mm512_mul_pd(l1, w1), q2 = _mm512_mul_pd(l2, w2);
                const __m512d s = _mm512_div_pd(_mm512_set1_pd(1.0), _mm512_add_pd(_mm512_add_pd(q0, q1), q2));
                z = _mm512_mul_pd(area, s);
                b1 = _mm512_mul_pd(q1, s);
                b2 = _mm512_mul_pd(q2, s);
            } else {
                z = _mm512_mul_pd(
                    _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(l0, w0), _mm512_mul_pd(l1, w1)), _mm512_mul_pd(l2, w2)),
                    inv_area);
                b1 = _mm512_mul_pd(l1, inv_area);
                b2 = _mm512_mul_pd(l2, inv_area);
            }
            zf[half] = _mm512_cvtpd_ps(z);
            b1f[half] = _mm512_cvtpd_ps(b1);
            b2f[half] = _mm512_cvtpd_ps(b2);
        }
        const int first = (y - y0) * kTileSize + (x - x0);
        for (int r = 0; r < 2 * halves; ++r) {
            const __mmask8 covered = __mmask8((inside >> (4 * r)) & 0xF);
            const int p = first + r * kTileSize;
            auto row_of = [&](const __m256* v) TOONKIT_AVX512 {
                return r % 2 == 0 ? _mm256_castps256_ps128(v[r / 2]) : _mm256_extractf128_ps(v[r / 2], 1);
            };
            const __m128 z = row_of(zf);
            // Strict: the first triangle submitted wins a tie.
            const __mmask8 nearer =
                _mm_mask_cmp_ps_mask(covered, z, _mm_maskz_loadu_ps(covered, vis.depth + p), _CMP_LT_OQ);
            _mm_mask_storeu_ps(vis.depth + p, nearer, z);
            _mm_mask_storeu_ps(vis.u1 + p, nearer, row_of(b1f));
            _mm_mask_storeu_ps(vis.u2 + p, nearer, row_of(b2f));
            _mm_mask_storeu_ps(reinterpret_cast<float*>(vis.visible + p), nearer, index4);
        }
    };
    // One block, the common case, without the loops' branches.
    if (bx1 - bx0 < 4 && by1 - by0 < 4) {
        block(bx0, by0, block_row, by1 - by0 + 1);
        return;
    }
    for (int y = by0; y <= by1; y += 4) {
        __m512i e[3] = {block_row[0], block_row[1], block_row[2]};
        for (int x = bx0; x <= bx1; x += 4) {
            block(x, y, e, std::min(by1 - y, 3) + 1);
            for (int k = 0; k < 3; ++k) e[k] = _mm512_add_epi32(e[k], step4_x[k]);
        }
        for (int k = 0; k < 3; ++k) block_row[k] = _mm512_add_epi32(block_row[k], step4_y[k]);
    }
}
TOONKIT_AVX512_WARNINGS_END
#endif


// N and Nv at one pixel of triangle t from its interpolated object-space
// normal (null: the mesh has none).
void Rasterizer::write_normal(const InstanceSetup& inst, const ScreenTriangle& t, const Vec3* interpolated,
                              const Outputs& o, size_t out) const {
    Vec3 n(0.0f);
    if (interpolated) n = inst.normal_to_world * *interpolated;
    float len = glm::length(n);
    if (!(len > 1e-20f) || !std::isfinite(len)) {
        // Opposite corner normals cancelled (or none given): the face normal
        // is the only honest answer.
        const Mesh& mesh = *inst.mesh;
        const Vec3& p0 = mesh.positions[t.vertex[0]];
        n = inst.normal_to_world * glm::cross(mesh.positions[t.vertex[1]] - p0, mesh.positions[t.vertex[2]] - p0);
        len = glm::length(n);
    }
    n = len > 0.0f ? n * (1.0f / len) : Vec3(0.0f, 0.0f, 1.0f);
    if (t.flip) n = -n;
    if (o.n[0]) {
        o.n[0][out] = n.x;
        o.n[1][out] = n.y;
        o.n[2][out] = n.z;
    }
    if (o.nv[0]) {
        const Vec3 nv = glm::normalize(m_camera.camera_normal() * n);
        o.nv[0][out] = nv.x;
        o.nv[1][out] = nv.y;
        o.nv[2][out] = nv.z;
    }
}

// write_normal for every pending pixel of a tile (`rows` rows of it), four
// pixels of a row at a time where they belong to one instance, square roots
// and divisions included. The operations are write_normal's (glm's, spelled
// out), in its order, so both give the same bits; a lane that needs the face
// normal goes to write_normal.
void Rasterizer::finish_normals(const PendingNormals& pending, const TileVisibility& vis,
                                const ScreenTriangle* const* triangles, const Outputs& o, int rows) const {
    auto scalar = [&](int p) {
        const ScreenTriangle& t = *triangles[vis.visible[p]];
        const Vec3 m(pending.x[p], pending.y[p], pending.z[p]);
        write_normal(m_instances[t.instance], t, &m, o, size_t(p));
    };
#if defined(__SSE2__)
    const __m128i none = _mm_set1_epi32(int32_t(PendingNormals::kNone));
    const glm::mat3& c = m_camera.camera_normal();
    for (int p = 0; p < rows * kTileSize; p += 4) {
        const __m128i instance = _mm_load_si128(reinterpret_cast<const __m128i*>(pending.instance + p));
        const int idle = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(instance, none)));
        if (idle == 0xF) continue;
        const int first = __builtin_ctz(~idle & 0xF);
        const uint32_t which = pending.instance[p + first];
        const __m128i same_or_idle = _mm_or_si128(_mm_cmpeq_epi32(instance, _mm_set1_epi32(int32_t(which))),
                                                  _mm_cmpeq_epi32(instance, none));
        if (_mm_movemask_ps(_mm_castsi128_ps(same_or_idle)) != 0xF) {
            for (int l = 0; l < 4; ++l)
                if (!(idle >> l & 1)) scalar(p + l);
            continue;
        }
        const glm::mat3& m = m_instances[which].normal_to_world;
        const __m128 vx = _mm_load_ps(pending.x + p), vy = _mm_load_ps(pending.y + p), vz = _mm_load_ps(pending.z + p);
        // glm's mat3 * vec3: row r is m[0][r] * x + m[1][r] * y + m[2][r] * z.
        auto times = [](const glm::mat3& a, int r, __m128 x, __m128 y, __m128 z) {
            return _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(a[0][r]), x), _mm_mul_ps(_mm_set1_ps(a[1][r]), y)),
                              _mm_mul_ps(_mm_set1_ps(a[2][r]), z));
        };
        // glm's dot: (x * x + y * y) + z * z.
        auto dot = [](__m128 x, __m128 y, __m128 z) {
            return _mm_add_ps(_mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)), _mm_mul_ps(z, z));
        };
        __m128 nx = times(m, 0, vx, vy, vz), ny = times(m, 1, vx, vy, vz), nz = times(m, 2, vx, vy, vz);
        const __m128 len = _mm_sqrt_ps(dot(nx, ny, nz));
        // !(len > 1e-20) || !isfinite(len): the face normal, in write_normal.
        const __m128 usable = _mm_and_ps(_mm_cmpgt_ps(len, _mm_set1_ps(1e-20f)),
                                         _mm_cmplt_ps(len, _mm_set1_ps(std::numeric_limits<float>::infinity())));
        const __m128 inv_len = _mm_div_ps(_mm_set1_ps(1.0f), len);
        // Idle lanes' signs are stale, and their results unused.
        const __m128 sign = _mm_load_ps(reinterpret_cast<const float*>(pending.sign + p));
        nx = _mm_xor_ps(_mm_mul_ps(nx, inv_len), sign);
        ny = _mm_xor_ps(_mm_mul_ps(ny, inv_len), sign);
        nz = _mm_xor_ps(_mm_mul_ps(nz, inv_len), sign);
        // Lanes with nothing pending keep what the channel loop wrote.
        const __m128 lanes = _mm_castsi128_ps(_mm_andnot_si128(_mm_cmpeq_epi32(instance, none), _mm_set1_epi32(-1)));
        auto put = [&](float* plane, __m128 v) {
            const __m128 old = _mm_load_ps(plane + p);
            _mm_store_ps(plane + p, _mm_or_ps(_mm_and_ps(lanes, v), _mm_andnot_ps(lanes, old)));
        };
        if (o.n[0]) {
            put(o.n[0], nx);
            put(o.n[1], ny);
            put(o.n[2], nz);
        }
        if (o.nv[0]) {
            const __m128 cx = times(c, 0, nx, ny, nz), cy = times(c, 1, nx, ny, nz), cz = times(c, 2, nx, ny, nz);
            // glm's normalize: v * (1 / sqrt(dot(v, v))).
            const __m128 inv = _mm_div_ps(_mm_set1_ps(1.0f), _mm_sqrt_ps(dot(cx, cy, cz)));
            put(o.nv[0], _mm_mul_ps(cx, inv));
            put(o.nv[1], _mm_mul_ps(cy, inv));
            put(o.nv[2], _mm_mul_ps(cz, inv));
        }
        const int unusable = ~_mm_movemask_ps(usable) & ~idle & 0xF;
        for (int l = 0; l < 4; ++l)
            if (unusable >> l & 1) scalar(p + l);
    }
#else
    for (int p = 0; p < rows * kTileSize; ++p)
        if (pending.instance[p] != PendingNormals::kNone) scalar(p);
#endif
}

#if defined(TOONKIT_HAVE_AVX512)
TOONKIT_AVX512_WARNINGS_BEGIN
// finish_normals sixteen pixels at a time where they belong to one instance,
// with its operations in its order, so the same bits.
TOONKIT_AVX512 void Rasterizer::finish_normals_avx512(const PendingNormals& pending, const TileVisibility& vis,
                                                      const ScreenTriangle* const* triangles, const Outputs& o,
                                                      int rows) const {
    auto scalar = [&](int p) {
        const ScreenTriangle& t = *triangles[vis.visible[p]];
        const Vec3 m(pending.x[p], pending.y[p], pending.z[p]);
        write_normal(m_instances[t.instance], t, &m, o, size_t(p));
    };
    auto times = [&](const glm::mat3& a, int r, __m512 x, __m512 y, __m512 z) TOONKIT_AVX512 {
        return _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(a[0][r]), x), _mm512_mul_ps(_mm512_set1_ps(a[1][r]), y)),
            _mm512_mul_ps(_mm512_set1_ps(a[2][r]), z));
    };
    auto dot = [&](__m512 x, __m512 y, __m512 z) TOONKIT_AVX512 {
        return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(x, x), _mm512_mul_ps(y, y)), _mm512_mul_ps(z, z));
    };
    const __m512i none = _mm512_set1_epi32(int32_t(PendingNormals::kNone));
    const __m512 one = _mm512_set1_ps(1.0f);
    const glm::mat3& c = m_camera.camera_normal();
    static_assert(kTileSize % 16 == 0, "a tile's row is whole groups of sixteen");
    for (int p = 0; p < rows * kTileSize; p += 16) {
        const __m512i instance = _mm512_loadu_si512(pending.instance + p);
        const __mmask16 lanes = __mmask16(~_mm512_cmpeq_epi32_mask(instance, none));  // something pending
        if (lanes == 0) continue;
        const uint32_t which = pending.instance[p + __builtin_ctz(lanes)];
        if ((_mm512_cmpeq_epi32_mask(instance, _mm512_set1_epi32(int32_t(which))) & lanes) != lanes) {
            for (unsigned rest = lanes; rest != 0; rest &= rest - 1) scalar(p + __builtin_ctz(rest));
            continue;
        }
        const glm::mat3& m = m_instances[which].normal_to_world;
        const __m512 vx = _mm512_loadu_ps(pending.x + p), vy = _mm512_loadu_ps(pending.y + p),
                     vz = _mm512_loadu_ps(pending.z + p);
        __m512 nx = times(m, 0, vx, vy, vz), ny = times(m, 1, vx, vy, vz), nz = times(m, 2, vx, vy, vz);
        const __m512 len = _mm512_sqrt_ps(dot(nx, ny, nz));
        const __mmask16 usable =
            _mm512_cmp_ps_mask(len, _mm512_set1_ps(1e-20f), _CMP_GT_OQ) &
            _mm512_cmp_ps_mask(len, _mm512_set1_ps(std::numeric_limits<float>::infinity()), _CMP_LT_OQ);
        const __m512 inv_len = _mm512_div_ps(one, len);
        const __m512 sign = _mm512_loadu_ps(reinterpret_cast<const float*>(pending.sign + p));
        nx = _mm512_xor_ps(_mm512_mul_ps(nx, inv_len), sign);
        ny = _mm512_xor_ps(_mm512_mul_ps(ny, inv_len), sign);
        nz = _mm512_xor_ps(_mm512_mul_ps(nz, inv_len), sign);
        if (o.n[0]) {
            _mm512_mask_storeu_ps(o.n[0] + p, lanes, nx);
            _mm512_mask_storeu_ps(o.n[1] + p, lanes, ny);
            _mm512_mask_storeu_ps(o.n[2] + p, lanes, nz);
        }
        if (o.nv[0]) {
            const __m512 cx = times(c, 0, nx, ny, nz), cy = times(c, 1, nx, ny, nz), cz = times(c, 2, nx, ny, nz);
            const __m512 inv = _mm512_div_ps(one, _mm512_sqrt_ps(dot(cx, cy, cz)));
            _mm512_mask_storeu_ps(o.nv[0] + p, lanes, _mm512_mul_ps(cx, inv));
            _mm512_mask_storeu_ps(o.nv[1] + p, lanes, _mm512_mul_ps(cy, inv));
            _mm512_mask_storeu_ps(o.nv[2] + p, lanes, _mm512_mul_ps(cz, inv));
        }
        for (unsigned rest = lanes & ~usable; rest != 0; rest &= rest - 1) scalar(p + __builtin_ctz(rest));
    }
}
TOONKIT_AVX512_WARNINGS_END
#endif

// The background of the tiles in row `tile_row` that no triangle reaches
// (most tiles of a frame showing one object), straight to the planes: a run
// of such tiles side by side is one span per pixel row and plane, which the
// memory system takes faster than a tile's 128-byte pieces (a 1080p G-buffer,
// both threads writing: 3.0 ms in whole rows, 3.4 ms tile by tile).
void Rasterizer::fill_empty_tiles(int tile_row) {
    const size_t stride = size_t(m_options.width);
    const int y0 = tile_row * kTileSize, y1 = std::min(y0 + kTileSize, m_options.height) - 1;
    auto empty = [&](int tx) { return tile_is_empty(size_t(tile_row) * size_t(m_tiles_x) + size_t(tx)); };
    for (int tx = 0; tx < m_tiles_x;) {
        if (!empty(tx)) {
            ++tx;
            continue;
        }
        int end = tx + 1;
        while (end < m_tiles_x && empty(end)) ++end;
        const int x0 = tx * kTileSize, x1 = std::min(end * kTileSize, m_options.width);
        int k = 0;
        for_each_plane(m_out, [&](float* plane) {
            if (plane) {
                for (int y = y0; y <= y1; ++y)
                    fill_row(plane + size_t(y) * stride + size_t(x0), background_of(k), x1 - x0, m_avx512);
            }
            ++k;
        });
        tx = end;
    }
    end_streaming();
}

// A tile that some triangle reaches (fill_empty_tiles does the others).
template <bool kPerspective>
void Rasterizer::rasterize_tile(int tile, TileResult& result) {
    const int tx = tile % m_tiles_x, ty = tile / m_tiles_x;
    const int x0 = tx * kTileSize, y0 = ty * kTileSize;
    const int x1 = std::min(x0 + kTileSize, m_options.width) - 1, y1 = std::min(y0 + kTileSize, m_options.height) - 1;
    const size_t stride = size_t(m_options.width);
    TileVisibility vis;
    vis.clear();
    const bool want_normal = m_out.n[0] || m_out.nv[0];

    // The tile's triangles that reach a pixel of it, by the index the
    // visibility buffer holds. No nesting: a thread runs one tile at a time.
    static thread_local std::vector<const ScreenTriangle*> triangles;
    triangles.clear();
    // The one instance all of them are, if they are (TileConstants).
    uint32_t tile_instance = UINT32_MAX;
    bool mixed_instances = false;
    for (size_t r = m_range_start[tile]; r < m_range_start[tile + 1]; ++r) {
        const TileRange range = m_ranges[r];
        for (const ScreenTriangle* t = range.first; t != range.first + range.count; ++t) {
            const int bx0 = std::max(int(t->box[0]), x0), bx1 = std::min(int(t->box[2]), x1);
            const int by0 = std::max(int(t->box[1]), y0), by1 = std::min(int(t->box[3]), y1);
            if (bx0 > bx1 || by0 > by1) continue;
            const uint32_t index = uint32_t(triangles.size());
            triangles.push_back(t);
            if (t->instance != tile_instance) {
                mixed_instances = tile_instance != UINT32_MAX;
                tile_instance = t->instance;
            }
#if defined(__SSE2__)
            // The channels below read the corner normals of the visible
            // triangles in screen order, scattered over the mesh's array:
            // asked for now, they are in cache by then (the all-channel
            // G-buffer of the 871k dragon at 1080p: tile pass 21.4 -> 20.2 ms).
            if (want_normal) {
                if (const Vec3* normals = m_instances[t->instance].normals)
                    for (int c = 0; c < 3; ++c)
                        _mm_prefetch(reinterpret_cast<const char*>(normals + t->vertex[c]), _MM_HINT_T0);
            }
            if (t->small) {
#if defined(TOONKIT_HAVE_AVX512)
                if (m_avx512) {
                    cover_small_avx512<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
                    continue;
                }
#endif
                cover_small<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
                continue;
            }
#endif
            cover<kPerspective>(*t, index, bx0, by0, bx1, by1, x0, y0, vis);
        }
    }

    // The planes come with stale contents (see add_group_for_overwrite):
    // write_coverage writes Z, A, every background and the constant channels,
    // the loop below the rest at each covered pixel.
    TileChannels local;
    const Outputs o = local.view_of(m_out);
    const int rows = y1 - y0 + 1;
    TileConstants constant;
    if (tile_instance != UINT32_MAX && !mixed_instances) {
        const InstanceSetup& inst = m_instances[tile_instance];
        const Mesh& mesh = *inst.mesh;
        if (mesh.triangle_materials.empty()) {
            const uint32_t material = inst.instance->material;
            const Material& m = m_scene.materials[material];
            if (m.base_color_texture < 0) {
                const Vec3 color(m.base_color);
                constant.albedo = true;
                constant.albedo_value[0] = color.x;
                constant.albedo_value[1] = color.y;
                constant.albedo_value[2] = color.z;
            }
            constant.id = true;
            constant.id_value[0] = float(inst.instance->object_id);
            constant.id_value[1] = float(material_id(material));
        }
        constant.uv = mesh.uvs.size() != mesh.positions.size();
    }
    const CoveragePlanes coverage_planes_of_tile = coverage_planes(o, constant);
#if defined(TOONKIT_HAVE_AVX512)
    const TileCoverage coverage = m_avx512 ? write_coverage_avx512(vis, o, coverage_planes_of_tile, rows)
                                           : write_coverage_portable(vis, o, coverage_planes_of_tile, rows);
#else
    const TileCoverage coverage = write_coverage_portable(vis, o, coverage_planes_of_tile, rows);
#endif
    const bool write_uv = o.uv[0] && !constant.uv, write_albedo = o.albedo[0] && !constant.albedo;
    const bool write_id = o.id[0] && !constant.id;
    PendingNormals pending;
    if (want_normal) pending.clear();
    for (int y = 0; y < rows; ++y) {
        for (uint32_t row = coverage.row_covered[y]; row != 0; row &= row - 1) {
            const int p = y * kTileSize + __builtin_ctz(row);
            const size_t out = size_t(p);
            const ScreenTriangle* t = triangles[vis.visible[p]];
            // Barycentrics with respect to the mesh triangle's own corners.
            const float s1 = vis.u1[p], s2 = vis.u2[p], s0 = 1.0f - s1 - s2;
            Vec3 bary;
            if (t->corners >= 0) {
                const std::array<Vec3, 3>& c = m_corners[size_t(t->corners)];
                bary = s0 * c[0] + s1 * c[1] + s2 * c[2];
            } else {
                // Selected in integer registers: GCC makes the ternary a
                // branch, and whether a triangle's corners are swapped is a
                // coin toss the predictor loses (tiles 0.4 ms of the 871k
                // dragon's 1080p frame).
                const uint32_t swap = 0u - uint32_t(t->swapped);
                const uint32_t u1 = std::bit_cast<uint32_t>(s1), u2 = std::bit_cast<uint32_t>(s2);
                bary = Vec3(s0, std::bit_cast<float>((u1 & ~swap) | (u2 & swap)),
                            std::bit_cast<float>((u2 & ~swap) | (u1 & swap)));
            }
            const InstanceSetup& inst = m_instances[t->instance];
            const Mesh& mesh = *inst.mesh;
            const uint32_t* idx = t->vertex;
            if (want_normal) {
                if (const Vec3* normals = inst.normals) {
                    // Interpolated here, where the triangle is at hand; the
                    // rest, several pixels at a time in finish_normals.
                    const Vec3 m = bary.x * normals[idx[0]] + bary.y * normals[idx[1]] + bary.z * normals[idx[2]];
                    pending.x[p] = m.x;
                    pending.y[p] = m.y;
                    pending.z[p] = m.z;
                    pending.instance[p] = t->instance;
                    pending.sign[p] = t->flip ? 0x80000000u : 0u;
                } else {
                    write_normal(inst, *t, nullptr, o, out);
                }
            }
            if (!write_uv && !write_albedo && !write_id) continue;
            const uint32_t material = material_of(inst, t->triangle);
            Vec2 uv(0.0f);
            const bool has_uv = mesh.uvs.size() == mesh.positions.size();
            if (has_uv && (write_uv || write_albedo))
                uv = bary.x * mesh.uvs[idx[0]] + bary.y * mesh.uvs[idx[1]] + bary.z * mesh.uvs[idx[2]];
            // A NaN or infinite UV in the mesh must not reach the G-buffer
            // (or the EXR); the texture lookup reads it as 0 too.
            if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) uv = Vec2(0.0f);
            if (write_uv) {
                o.uv[0][out] = uv.x;
                o.uv[1][out] = uv.y;
            }
            if (write_albedo) {
                const Material& m = m_scene.materials[material];
                Vec3 color(m.base_color);
                if (m.base_color_texture >= 0) color *= Vec3(m_scene.textures[size_t(m.base_color_texture)].sample(uv));
                o.albedo[0][out] = color.x;
                o.albedo[1][out] = color.y;
                o.albedo[2][out] = color.z;
            }
            if (write_id) {
                o.id[0][out] = float(inst.instance->object_id);
                o.id[1][out] = float(material_id(material));
            }
        }
    }
    if (want_normal) {
#if defined(TOONKIT_HAVE_AVX512)
        if (m_avx512)
            finish_normals_avx512(pending, vis, triangles.data(), o, y1 - y0 + 1);
        else
#endif
            finish_normals(pending, vis, triangles.data(), o, y1 - y0 + 1);
    }
    int k = 0;
    for_each_plane(m_out, [&](float* plane) {
        if (plane) {
            for (int y = y0; y <= y1; ++y)
                store_row(plane + size_t(y) * stride + size_t(x0), local.values[k] + (y - y0) * kTileSize, x1 - x0 + 1,
                          m_avx512);
        }
        ++k;
    });
    end_streaming();
    result.covered = coverage.covered;
    result.z_min = coverage.z_min;
    result.z_max = coverage.z_max;
}

GBuffer Rasterizer::run(RasterStats* stats) {
    GBuffer gbuffer(m_options.width, m_options.height);
    for (const std::string& group : channel_groups()) {
        if (group == "A" || group == "Z" || m_options.groups.count(group)) gbuffer.add_group_for_overwrite(group);
    }
    for (const std::string& group : m_options.groups) channels_of(group);  // unknown names throw
    m_out = outputs_of(gbuffer);
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    prepare_instances();
    transform_vertices();
    const Clock::time_point t1 = Clock::now();
    m_corners.clear();
    m_chunks.resize((m_triangle_count + kChunkTriangles - 1) / kChunkTriangles);
    const size_t tiles_total = size_t(m_tiles_x) * size_t(m_tiles_y);
    m_tile_ends.assign(m_chunks.size() * tiles_total, 0);
    for (size_t c = 0; c < m_chunks.size(); ++c) {
        ChunkResult& chunk = m_chunks[c];
        chunk.tile_ends = m_tile_ends.data() + c * tiles_total;
        chunk.culled = chunk.clipped = chunk.outside = 0;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m_chunks.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c != r.end(); ++c) setup_chunk(c, m_chunks[c]);
    });
    const Clock::time_point t2 = Clock::now();
    bin();
    const Clock::time_point t3 = Clock::now();

    const int tiles = m_tiles_x * m_tiles_y;
    std::vector<TileResult>& results = m_tile_results;
    results.assign(size_t(tiles), TileResult{});
    // One pass of work items: first the rows of empty tiles, then the tiles
    // with triangles, so that the memory-bound fills run beside the tiles.
    std::vector<int>& busy = m_busy_tiles;
    busy.clear();
    for (int tile = 0; tile < tiles; ++tile)
        if (!tile_is_empty(size_t(tile))) busy.push_back(tile);
    const int items = m_tiles_y + int(busy.size());
    tbb::parallel_for(tbb::blocked_range<int>(0, items, 1), [&](const tbb::blocked_range<int>& r) {
        for (int item = r.begin(); item != r.end(); ++item) {
            if (item < m_tiles_y) {
                fill_empty_tiles(item);
                continue;
            }
            const int tile = busy[size_t(item - m_tiles_y)];
            if (m_camera.perspective())
                rasterize_tile<true>(tile, results[size_t(tile)]);
            else
                rasterize_tile<false>(tile, results[size_t(tile)]);
        }
    });
    const Clock::time_point t4 = Clock::now();
    if (stats) {
        *stats = RasterStats{};
        auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
        stats->vertices_ms = ms(t0, t1);
        stats->setup_ms = ms(t1, t2);
        stats->binning_ms = ms(t2, t3);
        stats->tiles_ms = ms(t3, t4);
        stats->triangles_in = m_triangle_count;
        stats->avx512 = m_avx512;
        for (const ChunkResult& c : m_chunks) {
            stats->triangles_culled += c.culled;
            stats->triangles_clipped += c.clipped;
            stats->triangles_outside += c.outside;
        }
        stats->tiles_x = m_tiles_x;
        stats->tiles_y = m_tiles_y;
        stats->tiles_total = size_t(tiles);
        stats->tile_has_geometry.resize(size_t(tiles));
        stats->tile_z_min.resize(size_t(tiles));
        stats->tile_z_max.resize(size_t(tiles));
        for (int tile = 0; tile < tiles; ++tile) {
            const TileResult& r = results[size_t(tile)];
            stats->pixels_covered += r.covered;
            stats->tile_has_geometry[size_t(tile)] = r.covered > 0 ? 1 : 0;
            stats->tile_z_min[size_t(tile)] = r.z_min;
            stats->tile_z_max[size_t(tile)] = r.z_max;
            if (r.covered == 0) ++stats->tiles_empty;
        }
    }
    return gbuffer;
}

}  // namespace

GBuffer rasterize_gbuffer(const Scene& scene, const Camera& camera, const RasterOptions& options,
                          RasterStats* stats) {
    if (options.width <= 0 || options.height <= 0)
        throw Error(located(scene.source, "raster", "image size must be positive, got " +
                                                        std::to_string(options.width) + "x" +
                                                        std::to_string(options.height)));
    if (options.width > (1 << 16) || options.height > (1 << 16))
        throw Error(located(scene.source, "raster", "image size above 65536 pixels a side"));
    check_camera(camera, scene.source);
    // Given back on success only: after an exception the pool simply makes
    // another one next time.
    std::unique_ptr<Scratch> scratch = scratch_pool().take();
    Rasterizer rasterizer(scene, camera, options, *scratch);
    GBuffer gbuffer;
    if (options.threads > 0) {
        tbb::task_arena arena(options.threads);
        gbuffer = arena.execute([&] { return rasterizer.run(stats); });
    } else {
        gbuffer = rasterizer.run(stats);
    }
    scratch_pool().give_back(std::move(scratch));
    return gbuffer;
}

}  // namespace toonkit
