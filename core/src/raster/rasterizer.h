// raster/rasterizer.h: the tiled G-buffer rasterizer's shared internals
// (its design is in toonkit/raster.h): the types its passes hand each other,
// the per-frame Rasterizer, and the AVX-512 kernels' declarations.
//
// Four passes, each parallel (but the third) and each independent of the
// thread count, each in a file of its own beside its AVX-512 kernels:
//   1. vertices (setup.cpp): every instance's vertices to clip space, once
//      per instance;
//   2. setup (setup.cpp): triangles in fixed chunks -> clipped, culled,
//      snapped screen triangles (24.8 fixed point), counted per (chunk, tile)
//      and sorted by tile into the chunk's bins, in submission order within
//      a tile;
//   3. binning (binning.cpp): every tile's list of ranges, one per chunk with
//      triangles there, in chunk order, so a tile sees its triangles in
//      submission order;
//   4. tiles (tiles.cpp): coverage and depth into a tile-local visibility
//      buffer (which triangle, which perspective-correct barycentrics), then
//      the requested channels are computed once per covered pixel, never for
//      hidden surfaces, into tile-local buffers written out to the planes one
//      plane at a time (background included: the planes are reused with stale
//      contents). Runs of tiles no triangle reaches get their background in
//      one span per row and plane (fill_empty_tiles).
// Every buffer a frame needs is kept for the next one (Scratch, and the
// planes through GBuffer::add_group_for_overwrite): on this kind of machine a
// fresh page costs more on first touch than the passes spend on it.
//
// Everything here is hidden in libtoonkit: not exported, so not
// interposable, and calls between the files are direct. What a hot loop
// calls is inline here or file-local where it is called, and the passes'
// one-caller helpers are inlined by force (GCC leaves a function with
// external linkage a call where, file-local, it inlined it).
#pragma once

#include "toonkit/camera.h"
#include "toonkit/motion.h"
#include "toonkit/raster.h"

#include <tbb/concurrent_vector.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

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

#pragma GCC visibility push(hidden)

namespace toonkit::raster_internal {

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

// m * (p, 1), rows in this order: (m[0][r] x + m[1][r] y) + (m[2][r] z +
// m[3][r]), the order transform_8 computes eight vertices at a time. Written
// out, not left to glm's operator*, so that the two paths' bits depend on
// this code alone and not on the order GLM's internals happen to use
// (Raster.test21 checks it on every processor, test12 the kernel against it
// where there is AVX-512).
inline DVec3 transform_point(const DMat4& m, const DVec3& p) {
    auto row = [&](int r) { return (m[0][r] * p.x + m[1][r] * p.y) + (m[2][r] * p.z + m[3][r]); };
    return {row(0), row(1), row(2)};
}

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

// Where an instance is one frame before and one frame after (RasterOptions::
// motion), for the motion channels.
struct InstanceMotion {
    const Vec3* positions_before = nullptr;  // object space, the mesh's vertices
    const Vec3* positions_after = nullptr;
    DMat4 to_camera_before{1.0}, to_camera_after{1.0};  // object to that frame's camera space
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
// loop GCC 12 otherwise leaves it a call.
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
inline int32_t snap(double pixel) {
    const double s = pixel * double(kSubpixel);
    return int32_t(s >= 0.0 ? s + 0.5 : s - 0.5);
}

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
// within a tile), read by the tile pass where they are, not copied into one
// array per tile.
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
    float* motion[4] = {};
};

// Every plane pointer of `o` (null ones too), for code that treats them alike.
// Inlined by force: the tile pass's write-out loops are its body, and a
// header template's copy is otherwise left a call.
template <typename O, typename F>
[[gnu::always_inline]] inline void for_each_plane(O& o, F&& fn) {
    fn(o.z);
    fn(o.a);
    for (auto& p : o.n) fn(p);
    for (auto& p : o.nv) fn(p);
    for (auto& p : o.albedo) fn(p);
    for (auto& p : o.uv) fn(p);
    for (auto& p : o.id) fn(p);
    for (auto& p : o.motion) fn(p);
}
constexpr int kChannelCount = 19;

// The background of the k-th plane in for_each_plane's order: Z's is +inf
// (no surface), every other plane's 0. The visibility buffer starts at Z's, so
// that its depth is already the Z plane (write_coverage).
constexpr float kDepthBackground = std::numeric_limits<float>::infinity();
constexpr float kPlaneBackground = 0.0f;
inline float background_of(int k) { return k == 0 ? kDepthBackground : kPlaneBackground; }

// Streaming stores are weakly ordered: a pass fences its own before it is done.
inline void end_streaming() {
#if defined(__SSE2__)
    _mm_sfence();
#endif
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
// Whether the processor has the AVX-512 subsets the kernels use.
bool has_avx512();

// Setup's first tests for 16 triangles at once (setup_avx512.cpp).
TOONKIT_AVX512 uint32_t filter_16(const SetupRun& run, uint32_t first, size_t& culled, size_t& outside);

// What the vertex pass needs of the view, for transform_8.
struct VertexTransform {
    DMat4 object_to_camera;
    double sx, sy, znear, zfar, guard, width, height;
    bool perspective;
};

// The vertex pass for 8 vertices (setup_avx512.cpp).
TOONKIT_AVX512 void transform_8(const VertexTransform& t, const Vec3* positions, ClipVertex* out);
#endif

struct TileVisibility;
struct PendingNormals;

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
    void prepare_motion();
    // (clip x, clip y, view depth, clip w) of a mesh vertex. The transform
    // pass and the clipper must get the same bits from it (a clipped
    // triangle's unclipped corners must snap where its neighbours' do), so
    // libtoonkit is built with -ffp-contract=off: inlined copies cannot fuse
    // a multiply and an add differently (core/CMakeLists.txt). Inline: the
    // transform pass runs it for every vertex.
    glm::dvec4 clip_position(const InstanceSetup& inst, size_t vertex) const {
        return m_camera.clip(transform_point(inst.object_to_camera, DVec3(inst.mesh->positions[vertex])));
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
    void write_motion(const ScreenTriangle& t, const Vec3& bary, const Outputs& o, size_t out) const;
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
    // With RasterOptions::motion: per instance, and the cameras of the frames
    // before and after.
    std::vector<InstanceMotion> m_motion;
    std::optional<CameraProjection> m_camera_before, m_camera_after;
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

}  // namespace toonkit::raster_internal

#pragma GCC visibility pop
